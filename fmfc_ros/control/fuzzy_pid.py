"""The baseline Fuzzy Logic PID (Sec. 5): a PID position loop with fuzzy-scheduled gains.

Per axis, kp and kd come from the same kind of Mamdani scheduler as FiPD (its own
scaling factors); the integral gain is fixed. There is no ultra-local model: instead,
as a conventional cascaded PID does, the thrust uses the nominal mass and feeds
gravity forward,

    a_k  = x''_d,k - (kp e_k + kd e'_k + ki integral(e_k))      (k = x, y, z)
    u_x  = a_x,   u_y = a_y,   u1 = m_nom (g + a_z) / (cos phi cos theta)

The integral is clamped to +-``integral_limit`` and frozen while the applied input is
saturated in the direction the integral would push it (anti-windup), and while the
reference keeps the vehicle on the ground and it is there: the controller keeps thrusting
there (the paper's Fuzzy PID does, Sec. 5.2), but the floor, not the controller, holds the
vehicle, so the error it integrates there (0.06 m of landing gear for 5 s, before
take-off) would only have to be unwound in flight.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from numba import njit

from fmfc_ros.control.model_free import AXES, _axes, fuzzy_schedulers, fuzzy_specs
from fmfc_ros.control.position import (COMMON_INTERNALS, AxisErrors, PositionController,
                                       PositionLoopConfig, VehicleEstimate)
from fmfc_ros.model.scalar import py_max, py_min
from fmfc_ros.params.spec import read_params

FUZZY_PID_SPECS = fuzzy_specs('fuzzy_pid') + (
    _axes('fuzzy_pid.ki', 'integral gain', '1/s^3', low_open=False),
    _axes('fuzzy_pid.integral_limit_m_s', 'bound on the integral of the error', 'm s'),
)


@njit(cache=True)
def integral_step(integral, error, dt_s, held_on_ground, commanded, applied, limit):
    """The axis's integral after ``error`` over ``dt_s``: frozen while the reference keeps the
    vehicle on the ground and when integrating would push further into a saturated input
    (a positive error integrates into a negative push, u = -ki * integral), clamped."""
    if dt_s > 0.0 and not held_on_ground:
        push = -error
        against = commanded != applied and ((commanded > applied and push > 0.0)
                                            or (commanded < applied and push < 0.0))
        if not against:
            return py_max(-limit, py_min(limit, integral + error * dt_s))
    return integral


@njit(cache=True)
def axis_acceleration(reference_acceleration, error, error_rate, integral, kp, kd, ki):
    """a = x''_d - (kp e + kd e' + ki integral(e))."""
    return reference_acceleration - (kp * error + kd * error_rate + ki * integral)


@njit(cache=True)
def collective_thrust(nominal_mass_kg, gravity_m_s2, accel_z, roll_rad, pitch_rad):
    """u1 = m_nom (g + a_z) / (cos phi cos theta), the tilt term at least 0.5."""
    tilt = py_max(math.cos(roll_rad) * math.cos(pitch_rad), 0.5)
    return nominal_mass_kg * (gravity_m_s2 + accel_z) / tilt


@njit(cache=True)
def bumpless_integral(applied, axis, gravity_m_s2, nominal_mass_kg, ki, limit):
    """The integral that gives the applied input at zero error (``_reset_state``)."""
    if axis < 2:
        accel = applied
    else:
        accel = applied / nominal_mass_kg - gravity_m_s2 if applied > 0.0 else 0.0
    if ki > 0.0:
        value = -accel / ki
        return py_max(-limit, py_min(limit, value))
    return 0.0


class FuzzyPidController(PositionController):
    name = 'fuzzy_pid'
    SPECS = FUZZY_PID_SPECS
    internal_names = tuple(f'{q}_{a}' for q in ('kp', 'kd', 'integral') for a in AXES) \
        + COMMON_INTERNALS

    def __init__(self, loop: PositionLoopConfig, params: Mapping[str, Any], where: str) -> None:
        values = read_params(FUZZY_PID_SPECS, params, where, allow_unknown=True)
        super().__init__(loop, values['fuzzy_pid.ground_idle'])
        self._schedulers = fuzzy_schedulers(values, 'fuzzy_pid')
        self._ki = values['fuzzy_pid.ki']
        self._limit = values['fuzzy_pid.integral_limit_m_s']
        self.integral = [0.0, 0.0, 0.0]
        self.kp = [0.0, 0.0, 0.0]
        self.kd = [0.0, 0.0, 0.0]

    def _virtual_inputs(self, est: VehicleEstimate, errors: AxisErrors, dt_s: float):
        accel = [0.0, 0.0, 0.0]
        for k in range(3):
            e, de = errors.error_m[k], errors.error_rate_m_s[k]
            self.integral[k] = integral_step(self.integral[k], e, dt_s, self.held_on_ground,
                                             self.commanded[k], self.applied[k], self._limit[k])
            kp, kd = self._schedulers[k].gains(e, de)
            self.kp[k], self.kd[k] = kp, kd
            accel[k] = axis_acceleration(errors.reference_acceleration_m_s2[k], e, de,
                                         self.integral[k], kp, kd, self._ki[k])
        u1 = collective_thrust(self.loop.nominal_mass_kg, self.loop.gravity_m_s2, accel[2],
                               est.roll_rad, est.pitch_rad)
        return accel[0], accel[1], u1

    def _reset_state(self, applied) -> None:
        # Choose the integral so that the next output equals the applied inputs at zero
        # error (bumpless): ki * integral = -(applied acceleration).
        for k in range(3):
            self.integral[k] = bumpless_integral(float(applied[k]), k, self.loop.gravity_m_s2,
                                                 self.loop.nominal_mass_kg, self._ki[k],
                                                 self._limit[k])

    def internals(self) -> dict[str, float]:
        out = {}
        for k, a in enumerate(AXES):
            out[f'kp_{a}'] = self.kp[k]
            out[f'kd_{a}'] = self.kd[k]
            out[f'integral_{a}'] = self.integral[k]
        out.update(self.common_internals())
        return out
