"""The attitude loop alone: a roll step flown on the plant, to compare attitude controllers.

``attitude_step_response`` flies the nominal vehicle (no wind, the plant's default
physics rate, 1 kHz as config/sim.yaml) in free air (no ground: the vehicle drifts for
the whole window) from hover, asks for a roll step at t = 0 and holds each rotor command
for one control period, as the engine does. The thrust keeps the weight carried at the
desired tilt, T = m g / (cos roll_d cos pitch_d), so the step is an attitude test, not an
altitude one.

The step, the window and the band are ``config/step_response.yaml``'s (``StepSettings``).
The window is long enough that the response is at its steady behaviour: the metrics
(``step_metrics``) include the steady-state error and the drift over the window's last
part, and ``steady`` says whether the response was quiet there; settling is the last exit
from the band within the window (inf if the response ends outside it).

Two settings of the plant (``SETTINGS``):

- ``as_flown``: the vehicle as every run flies it. In a held tilt it accelerates
  sideways, and the rotor drag, which acts at the rotor hubs above the centre of gravity
  (docs/plant.md), rolls it back towards level.
- ``attitude_alone``: the same vehicle with the aerodynamic terms that turn its motion
  through the air into a moment removed (``attitude_alone_vehicle``): the attitude
  dynamics no longer depend on the translation, so the response is the controller's and
  the rigid body's alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from fmfc_ros.control.factory import make_attitude_controller
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.rotation import euler_zyx, rotation_matrix
from fmfc_ros.model.samples import NS_PER_S, AttitudeThrustCommand, seconds
from fmfc_ros.model.vehicle import VehicleParams, World
from fmfc_ros.params.files import ParameterError, config_path, params_for_node
from fmfc_ros.params.spec import Spec, read_params
from sim_node.aerodynamics import rotor_wrench
from sim_node.dynamics import plant_constants
from sim_node.plant import Quadrotor

START_HEIGHT_M = 2.0          # where the step starts (no ground: only the frame's origin)
RISE_FROM, RISE_TO = 0.1, 0.9

STEP_RESPONSE_SPECS = (
    Spec('step_deg', 'float', 'the roll step asked for at t = 0', 'deg', low=0.0, low_open=True,
         high=80.0),
    Spec('window_s', 'float', 'how long each step is flown and measured', 's', low=0.0,
         low_open=True, high=3600.0),
    Spec('steady_part_s', 'float', 'the end of the window over which the steady-state error and '
         'the drift are measured', 's', low=0.0, low_open=True, high=3600.0),
    Spec('settling_band', 'float', 'settling band, a fraction of the step either side of it', '',
         low=0.0, low_open=True, high=1.0),
    Spec('max_drift_percent_per_s', 'float', 'largest slope over the steady part for the '
         'response to count as steady', '%/s', low=0.0, high=100.0),
)

#: The plant settings a step is flown in (see the module's docstring).
SETTINGS = ('as_flown', 'attitude_alone')


@dataclass(frozen=True)
class StepSettings:
    step_deg: float
    window_s: float
    steady_part_s: float
    settling_band: float
    max_drift_percent_per_s: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str,
                    prefix: str = 'step_response.') -> 'StepSettings':
        values = read_params(STEP_RESPONSE_SPECS, params, where, prefix)
        if values['steady_part_s'] >= values['window_s']:
            raise ParameterError(f'{where}: parameter {prefix}steady_part_s = '
                                 f'{values["steady_part_s"]:g} must be shorter than '
                                 f'{prefix}window_s = {values["window_s"]:g}')
        return cls(**values)

    @property
    def step_rad(self) -> float:
        return math.radians(self.step_deg)


def load_step_settings(files: Sequence[str | Path] | None = None) -> StepSettings:
    """The step's settings (default: the packaged config/step_response.yaml)."""
    files = list(files) if files else [config_path('step_response.yaml')]
    where = ', '.join(str(f) for f in files)
    return StepSettings.from_params(params_for_node(files, '/step_response'), where)


def attitude_alone_vehicle(vehicle: VehicleParams) -> VehicleParams:
    """``vehicle`` without the aerodynamic moments of its motion through the air: the rotor
    plane at the centre of gravity (no moment of the hub drag), no rotor drag and no rolling
    moment. The airframe drag, a force at the centre of gravity, stays; thrust, drag torque
    and gyroscopic coupling are untouched."""
    return vehicle.scaled(rotor_height_m=0.0, rotor_drag_coefficient_n_s2_m=0.0,
                          rolling_moment_coefficient_n_s2=0.0)


def hub_at_cg_vehicle(vehicle: VehicleParams) -> VehicleParams:
    """``vehicle`` with only its rotor plane moved to the centre of gravity (rotor drag and
    rolling moment kept): what the hub height alone does."""
    return vehicle.scaled(rotor_height_m=0.0)


#: Each plant setting's vehicle from the nominal one: SETTINGS, and ``hub_at_cg`` (the
#: hub height's share of the difference between them).
PLANT_VEHICLES = {'as_flown': lambda vehicle: vehicle, 'attitude_alone': attitude_alone_vehicle,
                  'hub_at_cg': hub_at_cg_vehicle}


def attitude_step_response(params: Mapping[str, Any], controller_type: str,
                           setting: str = 'as_flown', settings: StepSettings | None = None,
                           window_s: float | None = None, steady_part_s: float | None = None,
                           where: str = 'attitude_step_response') -> dict[str, Any]:
    """Fly the roll step of ``settings`` (default: config/step_response.yaml's) with the
    attitude controller ``controller_type`` (any of fmfc_ros.control.registry's) built from
    the attitude controller's ``params`` (vehicle, world and loop included), on the nominal
    vehicle in ``setting`` (one of PLANT_VEHICLES). ``window_s`` and ``steady_part_s`` replace the
    settings' (to check that a longer window changes nothing).

    Returns ``step_metrics``'s figures, the window, the setting and the roll at every
    control instant."""
    s = settings if settings is not None else load_step_settings()
    window_s = s.window_s if window_s is None else window_s
    steady_part_s = s.steady_part_s if steady_part_s is None else steady_part_s
    step_rad = s.step_rad
    if setting not in PLANT_VEHICLES:
        raise ValueError(f'setting = {setting!r} is not one of {", ".join(PLANT_VEHICLES)}')
    if not (math.isfinite(step_rad) and 0.0 < abs(step_rad) < 0.5 * math.pi):
        raise ValueError(f'step_rad = {step_rad!r} must be finite, non-zero and below pi/2 in size')
    if not (math.isfinite(window_s) and window_s > 0.0):
        raise ValueError(f'window_s = {window_s!r} must be positive')
    if not (math.isfinite(steady_part_s) and 0.0 < steady_part_s < window_s):
        raise ValueError(f'steady_part_s = {steady_part_s!r} must be positive and shorter than '
                         f'the window ({window_s!r} s)')
    controller = make_attitude_controller(params, where, controller_type)
    vehicle = VehicleParams.from_params(params, where)
    world = World.from_params(params, where)
    period_ns = control_period_ns(params, where)
    hover = vehicle.hover_rotor_speed_rad_s(world.gravity_m_s2)
    plant_vehicle = PLANT_VEHICLES[setting](vehicle)
    plant = Quadrotor(plant_vehicle, world,
                      initial_position_m=(0.0, 0.0, world.ground_height_m + START_HEIGHT_M),
                      initial_rotor_speed_rad_s=(hover,) * vehicle.rotor_count, ground_contact=False)
    pitch_rad = 0.0
    thrust_n = vehicle.mass_kg * world.gravity_m_s2 / (math.cos(step_rad) * math.cos(pitch_rad))
    steps = int(round(window_s * NS_PER_S / period_ns))
    t_s, roll_rad = [], []
    for k in range(steps + 1):
        odom = plant.ground_truth()
        t_s.append(seconds(odom.stamp_ns))
        roll_rad.append(euler_zyx(*odom.orientation_wxyz)[0])
        if k == steps:
            break
        command = AttitudeThrustCommand(odom.stamp_ns, step_rad, pitch_rad, 0.0, thrust_n, 0.0)
        plant.advance(controller.update(odom, command).rotor_speed_rad_s, period_ns)
    t, roll = np.array(t_s), np.array(roll_rad)
    metrics = step_metrics(t, roll, step_rad, s.settling_band, steady_part_s)
    return {'controller_type': controller_type, 'setting': setting, 'step_rad': step_rad,
            'window_s': window_s, 'steady_part_s': steady_part_s,
            'settling_band': s.settling_band,
            'max_drift_percent_per_s': s.max_drift_percent_per_s, **metrics,
            'steady': is_steady(metrics, s.max_drift_percent_per_s),
            't_s': t, 'roll_rad': roll}


def step_metrics(t_s: np.ndarray, y: np.ndarray, step: float, band: float,
                 steady_part_s: float) -> dict[str, Any]:
    """The figures of ``y`` (starting at 0) after a step to ``step``, within the window
    ``t_s`` spans:

    - ``rise_time_s``: 10 % to 90 % of the step (first crossings; inf if never reached);
    - ``settling_time_s``: the last exit from the +-``band`` band (a fraction of the step)
      within the window; inf if the response ends outside it;
    - ``overshoot_percent``: the largest excess over the step, % of the step (0 if none);
    - ``steady_error_percent``: the mean of ``y - step`` over the last ``steady_part_s`` of
      the window, % of the step;
    - ``drift_percent_per_s``: the least-squares slope of ``y`` there, % of the step per s;
    - ``band_changes_in_steady_part``: whether the response enters or leaves the band
      within that last part.

    Crossing times are interpolated linearly between samples."""
    t_s = np.asarray(t_s, dtype=np.float64)
    x = np.asarray(y, dtype=np.float64) / step     # normalised: the target is 1
    start, end = _first_crossing(t_s, x, RISE_FROM), _first_crossing(t_s, x, RISE_TO)
    rise = end - start if math.isfinite(end) else math.inf
    outside = np.abs(x - 1.0) > band
    out_idx = np.flatnonzero(outside)
    if out_idx.size == 0:
        settling = float(t_s[0])
    elif out_idx[-1] == len(x) - 1:
        settling = math.inf
    else:
        i = out_idx[-1]
        edge = 1.0 + math.copysign(band, x[i] - 1.0)
        settling = _interpolate(t_s[i], x[i], t_s[i + 1], x[i + 1], edge)
    tail = t_s >= t_s[-1] - steady_part_s - 1e-12
    if np.count_nonzero(tail) < 2:
        raise ValueError(f'steady_part_s = {steady_part_s!r} holds fewer than two samples')
    slope = float(np.polyfit(t_s[tail] - t_s[tail][0], x[tail], 1)[0])
    return {'rise_time_s': float(rise), 'settling_time_s': float(settling),
            'overshoot_percent': float(max(0.0, (np.max(x) - 1.0) * 100.0)),
            'steady_error_percent': float((np.mean(x[tail]) - 1.0) * 100.0),
            'drift_percent_per_s': slope * 100.0,
            'band_changes_in_steady_part': bool(outside[tail].any() and not outside[tail].all())}


def is_steady(metrics: Mapping[str, Any], max_drift_percent_per_s: float) -> bool:
    """Whether a response was at its steady behaviour at the end of its window: it drifted
    less than ``max_drift_percent_per_s`` over the steady part and stayed in (or out of)
    the band there."""
    return (abs(metrics['drift_percent_per_s']) <= max_drift_percent_per_s
            and not metrics['band_changes_in_steady_part'])


def held_tilt_drag(params: Mapping[str, Any], tilt_rad: float,
                   where: str = 'held_tilt_drag') -> dict[str, float]:
    """The nominal vehicle held at roll ``tilt_rad`` with the weight carried (thrust
    m g / cos tilt, all rotors equal) in still air, at the sideways velocity where the
    drag balances the tilt: that velocity (body frame) and the plant's aerodynamic moments
    there (``sim_node.aerodynamics.rotor_wrench``, body rates zero).

    The velocity solves R K R^T v = T z_b - m g e_z with K the linear drag of the plant's
    model (per body axis: the rotors' sum |omega| c_drag perpendicular to their axis, plus
    the airframe's). ``roll_moment_hub_n_m`` is the part of the roll moment that comes from
    the drag acting at the hub height (the same with the rotor plane at the centre of
    gravity subtracted)."""
    vehicle = VehicleParams.from_params(params, where)
    world = World.from_params(params, where)
    thrust = vehicle.mass_kg * world.gravity_m_s2 / math.cos(tilt_rad)
    speed = math.sqrt(thrust / vehicle.total_thrust_coefficient_n_s2())
    rotor_drag = vehicle.rotor_count * speed * vehicle.rotor_drag_coefficient_n_s2_m
    body = vehicle.body_drag_coefficient_n_s_m
    k = np.diag([rotor_drag + body[0], rotor_drag + body[1], body[2]])
    half = 0.5 * tilt_rad
    r = rotation_matrix(math.cos(half), math.sin(half), 0.0, 0.0)
    z_b = r[:, 2]
    v_world = np.linalg.solve(r @ k @ r.T, thrust * z_b - np.array(
        [0.0, 0.0, vehicle.mass_kg * world.gravity_m_s2]))
    v_body = r.T @ v_world
    speeds = np.full(vehicle.rotor_count, speed)

    def moment(v: VehicleParams) -> np.ndarray:
        return rotor_wrench(speeds, v_body, 0.0, 0.0, 0.0, plant_constants(v, world))[1]
    total = moment(vehicle)
    level = moment(vehicle.scaled(rotor_height_m=0.0))
    return {'tilt_rad': tilt_rad, 'thrust_n': thrust, 'rotor_speed_rad_s': speed,
            'velocity_body_m_s': tuple(float(c) for c in v_body),
            'roll_moment_n_m': float(total[0]), 'pitch_moment_n_m': float(total[1]),
            'roll_moment_hub_n_m': float(total[0] - level[0])}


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


__all__ = ['SETTINGS', 'PLANT_VEHICLES', 'STEP_RESPONSE_SPECS', 'hub_at_cg_vehicle', 'StepSettings', 'load_step_settings',
           'attitude_alone_vehicle', 'attitude_step_response', 'step_metrics', 'is_steady',
           'held_tilt_drag']
