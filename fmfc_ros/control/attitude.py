"""The inner (attitude) loop: PID on roll, pitch and yaw (paper eqs. 28-29), then the mixer.

    e_phi = phi_des - phi,  e_theta = theta_des - theta,  e_psi = wrap(psi_des - psi)
    u_{2,3,4} = kp e + ki integral(e) - kd w_body

The derivative acts on the measured body rates (no derivative kick on set-point steps;
p, q, r equal the Euler rates near level flight, eq. 8). The integral is clamped to
+-``integral_limit`` (anti-windup). The torques and the thrust u1 go through the "+"
mixer with the nominal vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from numba import njit

from fmfc_ros.control.mixer import Mixer, mixer_speeds
from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.model.rotation import euler_zyx, wrap_angle
from fmfc_ros.model.scalar import py_max, py_min
from fmfc_ros.model.samples import AttitudeThrustCommand, MotorSpeedCommand, OdometrySample, seconds
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams


def _axes(name: str, description: str, unit: str) -> Spec:
    return Spec(name, 'float[]', description + ' (roll, pitch, yaw)', unit, low=0.0, high=1.0e3,
                length=3)


#: Shared by the attitude controllers that go through the package's mixer (pid, lee).
MIXER_SPEC = Spec('mixer.max_collective_boost_fraction', 'float', 'how far the mixer may raise '
                  'the collective thrust to keep the torques when a rotor would go below zero, '
                  'as a fraction of sum C_f omega_max^2 (beyond it the torques give way together)',
                  '', low=0.0, high=1.0)

ATTITUDE_SPECS = (
    _axes('attitude.kp', 'proportional gain', 'N m/rad'),
    _axes('attitude.ki', 'integral gain', 'N m/(rad s)'),
    _axes('attitude.kd', 'derivative gain on the measured body rate', 'N m s/rad'),
    _axes('attitude.integral_limit_rad_s', 'bound on the integral of the angle error', 'rad s'),
    Spec('attitude.bandwidth_scale', 'float', "the closed loop's bandwidth scaled by this: kp x b^2, kd x b, ki x b^3 (the same damping; 1: the gains as given)",
         '', low=0.0, low_open=True, high=10.0),
    MIXER_SPEC,
)


@dataclass(frozen=True)
class AttitudeGains:
    kp: tuple[float, float, float]
    ki: tuple[float, float, float]
    kd: tuple[float, float, float]
    integral_limit_rad_s: tuple[float, float, float]
    max_collective_boost_fraction: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'AttitudeGains':
        v = read_params(ATTITUDE_SPECS, params, where, allow_unknown=True)
        b = v['attitude.bandwidth_scale']
        return cls(tuple(k * b ** 2 for k in v['attitude.kp']),
                   tuple(k * b ** 3 for k in v['attitude.ki']),
                   tuple(k * b for k in v['attitude.kd']),
                   v['attitude.integral_limit_rad_s'], v['mixer.max_collective_boost_fraction'])


@njit(cache=True)
def pid_law(gains, integral, dt_s, qw, qx, qy, qz, p, q, r, roll_des, pitch_des, yaw_des,
            thrust_n, inverse, cf, top, boost_n, speeds):
    """One step of the attitude PID and the mixer: rotor speeds into ``speeds``, the
    integral (3,) in place; returns the torques and the angle errors. ``gains`` rows: kp,
    ki, kd, integral limit. The Python loop (``AttitudeController.update``) and the
    compiled loop (``fmfc_ros.engine.compiled``) both call this."""
    roll, pitch, yaw = euler_zyx(qw, qx, qy, qz)
    e0, e1, e2 = roll_des - roll, pitch_des - pitch, wrap_angle(yaw_des - yaw)
    t0 = t1 = t2 = 0.0
    for k in range(3):
        error = e0 if k == 0 else (e1 if k == 1 else e2)
        rate = p if k == 0 else (q if k == 1 else r)
        if dt_s > 0.0:
            limit = gains[3, k]
            integral[k] = py_max(-limit, py_min(limit, integral[k] + error * dt_s))
        torque = gains[0, k] * error + gains[1, k] * integral[k] - gains[2, k] * rate
        if k == 0:
            t0 = torque
        elif k == 1:
            t1 = torque
        else:
            t2 = torque
    if thrust_n <= 0.0:
        # No thrust asked (on the ground): rotors stopped, integrators held at zero.
        integral[:] = 0.0
        speeds[:] = 0.0
    else:
        mixer_speeds(thrust_n, t0, t1, t2, inverse, cf, top, boost_n, speeds)
    return t0, t1, t2, e0, e1, e2


class AttitudeController:
    """Attitude PID and mixer: attitude/thrust command + odometry -> rotor speeds.

    The attitude-controller interface (docs/plugins.md): built from the node's parameters
    with ``cls(params, where)``; ``update``, ``hold_command``, ``rotor_speeds_rad_s``,
    ``internals`` and ``internal_names``, an ``integral`` list, and ``SPECS``."""

    name = 'pid'
    #: The command's fields this law uses (the attitude loop checks them, finite).
    command_fields = ('roll_rad', 'pitch_rad', 'yaw_rad', 'thrust_n')
    SPECS = ATTITUDE_SPECS
    internal_names = ('torque_x', 'torque_y', 'torque_z', 'error_roll', 'error_pitch',
                      'error_yaw', 'integral_roll', 'integral_pitch', 'integral_yaw')

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        self.gains = AttitudeGains.from_params(params, where)
        vehicle = VehicleParams.from_params(params, where)
        self.mixer = Mixer(vehicle, self.gains.max_collective_boost_fraction
                           * vehicle.max_total_thrust_n())
        g = self.gains
        self._gain_rows = np.array([g.kp, g.ki, g.kd, g.integral_limit_rad_s], dtype=np.float64)
        self.integral = [0.0, 0.0, 0.0]
        self.error = [0.0, 0.0, 0.0]
        self.torque_n_m = (0.0, 0.0, 0.0)
        self._last_stamp_ns: int | None = None
        self._stopped = (0.0,) * self.mixer.rotor_count
        self._last_speeds = self._stopped

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]
        self._last_stamp_ns = None

    def update(self, odom: OdometrySample, command: AttitudeThrustCommand) -> MotorSpeedCommand:
        """Rotor speeds for ``command`` given the attitude in ``odom``; raises InvalidInputError."""
        q, rates = odom.orientation_wxyz, odom.angular_velocity_body_rad_s   # checked by the loop
        if self._last_stamp_ns is not None and odom.stamp_ns <= self._last_stamp_ns:
            raise InvalidInputError(f'odometry stamp {odom.stamp_ns} ns is not after the last '
                                    f'one ({self._last_stamp_ns} ns)')
        dt_s = 0.0 if self._last_stamp_ns is None else seconds(odom.stamp_ns - self._last_stamp_ns)
        self._last_stamp_ns = odom.stamp_ns
        integral = np.array(self.integral, dtype=np.float64)
        speeds = np.empty(self.mixer.rotor_count)
        t0, t1, t2, e0, e1, e2 = pid_law(
            self._gain_rows, integral, dt_s, q[0], q[1], q[2], q[3], rates[0], rates[1],
            rates[2], command.roll_rad, command.pitch_rad, command.yaw_rad, command.thrust_n,
            self.mixer._inverse_rows, self.mixer._cf, self.mixer._max_thrust,
            self.mixer.max_collective_boost_n, speeds)
        self.integral = integral.tolist()
        self.error = [e0, e1, e2]
        self.torque_n_m = (t0, t1, t2)
        self._last_speeds = self._stopped if command.thrust_n <= 0.0 else tuple(speeds.tolist())
        return MotorSpeedCommand(odom.stamp_ns, self._last_speeds)

    def rotor_speeds_rad_s(self, thrust_n: float) -> tuple[float, ...]:
        """Equal rotor speeds for a pure collective thrust (the failsafe's open-loop descent)."""
        return self.mixer.rotor_speeds_rad_s(thrust_n, (0.0, 0.0, 0.0))

    def hold_command(self, stamp_ns: int) -> MotorSpeedCommand:
        """What to send when an input is refused: the last rotor speeds."""
        return MotorSpeedCommand(stamp_ns, self._last_speeds)

    def internals(self) -> dict[str, float]:
        return {'torque_x': self.torque_n_m[0], 'torque_y': self.torque_n_m[1],
                'torque_z': self.torque_n_m[2], 'error_roll': self.error[0],
                'error_pitch': self.error[1], 'error_yaw': self.error[2],
                'integral_roll': self.integral[0], 'integral_pitch': self.integral[1],
                'integral_yaw': self.integral[2]}


__all__ = ['ATTITUDE_SPECS', 'MIXER_SPEC', 'AttitudeGains', 'AttitudeController', 'pid_law']
