"""The attitude loop alone: a roll step flown on the plant, to compare attitude controllers.

``attitude_step_response`` flies the nominal vehicle (no wind, the plant's default
physics rate, 1 kHz as config/sim.yaml) from 2 m above the ground with the rotors at
hover speed, asks for a roll step at t = 0 and holds each rotor command for one control
period, as the engine does. The thrust keeps the weight carried at the desired tilt,
T = m g / (cos roll_d cos pitch_d), so the step is an attitude test, not an altitude one.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from fmfc_ros.control.factory import make_attitude_controller
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.rotation import euler_zyx
from fmfc_ros.model.samples import NS_PER_S, AttitudeThrustCommand, seconds
from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.plant import Quadrotor

START_HEIGHT_M = 2.0          # above the ground: room for the transient, no contact
SETTLING_BAND = 0.02          # +-2 % of the step
RISE_FROM, RISE_TO = 0.1, 0.9


def attitude_step_response(params: Mapping[str, Any], controller_type: str,
                           step_rad: float = math.radians(10), duration_s: float = 2.0,
                           where: str = 'attitude_step_response') -> dict[str, Any]:
    """Fly a roll step of ``step_rad`` for ``duration_s`` with the attitude controller
    ``controller_type`` (any of fmfc_ros.control.registry's) built from the attitude controller's
    ``params`` (vehicle, world and loop included); the plant is the same nominal vehicle.

    Returns rise time (10 % to 90 % of the step), settling time (after the last exit from
    the +-2 % band; inf if still outside at the end), overshoot (% of the step, 0 if none)
    and the roll at every control instant. Crossing times are interpolated linearly
    between control instants.
    """
    if not (math.isfinite(step_rad) and 0.0 < abs(step_rad) < 0.5 * math.pi):
        raise ValueError(f'step_rad = {step_rad!r} must be finite, non-zero and below pi/2 in size')
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f'duration_s = {duration_s!r} must be positive')
    controller = make_attitude_controller(params, where, controller_type)
    vehicle = VehicleParams.from_params(params, where)
    world = World.from_params(params, where)
    period_ns = control_period_ns(params, where)
    hover = vehicle.hover_rotor_speed_rad_s(world.gravity_m_s2)
    plant = Quadrotor(vehicle, world,
                      initial_position_m=(0.0, 0.0, world.ground_height_m + START_HEIGHT_M),
                      initial_rotor_speed_rad_s=(hover,) * 4)
    pitch_rad = 0.0
    thrust_n = vehicle.mass_kg * world.gravity_m_s2 / (math.cos(step_rad) * math.cos(pitch_rad))
    steps = int(round(duration_s * NS_PER_S / period_ns))
    t_s, roll_rad = [], []
    for k in range(steps + 1):
        odom = plant.state().ground_truth()
        t_s.append(seconds(odom.stamp_ns))
        roll_rad.append(euler_zyx(*odom.orientation_wxyz)[0])
        if k == steps:
            break
        command = AttitudeThrustCommand(odom.stamp_ns, step_rad, pitch_rad, 0.0, thrust_n, 0.0)
        plant.advance(controller.update(odom, command).rotor_speed_rad_s, period_ns)
    t, roll = np.array(t_s), np.array(roll_rad)
    return {'controller_type': controller_type, 'step_rad': step_rad,
            **step_metrics(t, roll, step_rad), 't_s': t, 'roll_rad': roll}


def step_metrics(t_s: np.ndarray, y: np.ndarray, step: float) -> dict[str, float]:
    """Rise time, settling time and overshoot of ``y`` (starting at 0) after a step to ``step``."""
    x = np.asarray(y, dtype=np.float64) / step     # normalised: the target is 1
    start, end = _first_crossing(t_s, x, RISE_FROM), _first_crossing(t_s, x, RISE_TO)
    rise = end - start if math.isfinite(end) else math.inf
    outside = np.flatnonzero(np.abs(x - 1.0) > SETTLING_BAND)
    if outside.size == 0:
        settling = float(t_s[0])
    elif outside[-1] == len(x) - 1:
        settling = math.inf
    else:
        i = outside[-1]
        edge = 1.0 + math.copysign(SETTLING_BAND, x[i] - 1.0)
        settling = _interpolate(t_s[i], x[i], t_s[i + 1], x[i + 1], edge)
    return {'rise_time_s': float(rise), 'settling_time_s': float(settling),
            'overshoot_percent': float(max(0.0, (np.max(x) - 1.0) * 100.0))}


def _first_crossing(t_s: np.ndarray, x: np.ndarray, level: float) -> float:
    above = np.flatnonzero(x >= level)
    if above.size == 0:
        return math.inf
    i = above[0]
    if i == 0:
        return float(t_s[0])
    return _interpolate(t_s[i - 1], x[i - 1], t_s[i], x[i], level)


def _interpolate(t0: float, x0: float, t1: float, x1: float, level: float) -> float:
    return float(t0 + (t1 - t0) * (level - x0) / (x1 - x0))


__all__ = ['attitude_step_response', 'step_metrics']
