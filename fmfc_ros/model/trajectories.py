"""Reference trajectories with analytic velocity and acceleration (the model-free law
needs x''_d).

- ``waypoints``: timed waypoints joined by the smooth step of docs/paper.md,
  ``s5(s) = s^5 / (s^5 + (D - s)^5)`` over ``D`` seconds. The paper's square (its
  appendix, garbled; docs/paper.md gives the reading) is the waypoint list in
  ``config/trajectories.yaml``: z_d = 2 s5(t-5) - 2 s5(t-40), x_d = 2 s5(t-10) -
  2 s5(t-25), y_d = 2 s5(t-15) - 2 s5(t-30).
- ``aggressive``: the paper's Sec. 5.3 climb then figure eight at 5 m.
- ``hover``: hold a point.
- ``circle``: a horizontal circle, optionally climbing (a helix); a trajectory the paper
  does not use, kept for held-out checks of the tuning.

Each class has one sampling method, ``sample(stamp_ns) -> ReferenceSample``; yaw is
carried as a quaternion, as MultiDOFJointTrajectoryPoint carries it.
"""
from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence


from fmfc_ros.params.blocks import block_names, named_block
from fmfc_ros.params.files import ParameterError, config_path, params_for_node
from fmfc_ros.model.rotation import yaw_quaternion
from fmfc_ros.model.samples import ReferenceSample, seconds
from fmfc_ros.params.spec import Spec, read_params

ZERO3 = (0.0, 0.0, 0.0)


def smooth_step(s: float, duration_s: float) -> tuple[float, float, float]:
    """s5 and its first two derivatives: 0 before 0, 1 after ``duration_s``."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= duration_s:
        return 1.0, 0.0, 0.0
    r = duration_s - s
    a, a1, a2 = s ** 5, 5.0 * s ** 4, 20.0 * s ** 3
    b, b1, b2 = r ** 5, -5.0 * r ** 4, 20.0 * r ** 3
    den = a + b
    num = a1 * b - a * b1
    value = a / den
    rate = num / den ** 2
    # d/ds of num / den^2, with num' = a2 b - a b2 and den' = a1 + b1.
    accel = ((a2 * b - a * b2) * den - 2.0 * num * (a1 + b1)) / den ** 3
    return value, rate, accel


def _sample(stamp_ns: int, position, velocity, acceleration, yaw: float,
            yaw_rate: float = 0.0, yaw_accel: float = 0.0) -> ReferenceSample:
    # Written out, not tuple(generator): this runs at every control step of a run.
    return ReferenceSample(
        stamp_ns=stamp_ns,
        position_m=(float(position[0]), float(position[1]), float(position[2])),
        orientation_wxyz=yaw_quaternion(yaw),
        velocity_m_s=(float(velocity[0]), float(velocity[1]), float(velocity[2])),
        angular_velocity_rad_s=(0.0, 0.0, float(yaw_rate)),
        acceleration_m_s2=(float(acceleration[0]), float(acceleration[1]), float(acceleration[2])),
        angular_acceleration_rad_s2=(0.0, 0.0, float(yaw_accel)),
    )


class Trajectory:
    """A reference defined for t >= 0 over ``duration_s`` seconds."""

    name: str
    duration_s: float

    def sample(self, stamp_ns: int) -> ReferenceSample:
        raise NotImplementedError


@dataclass(frozen=True)
class SmoothWaypoints(Trajectory):
    """p(t) = p_0 + sum_k (p_k - p_{k-1}) s5(t - t_k): each leg starts at its time t_k."""

    start_position_m: tuple[float, float, float]
    start_yaw_rad: float
    times_s: tuple[float, ...]
    positions_m: tuple[tuple[float, float, float], ...]
    yaws_rad: tuple[float, ...]
    transition_s: float
    duration_s: float
    #: With a period > 0, the legs from ``repeat_from_s`` on repeat every period (a closed
    #: circuit flown lap after lap: the soak run).
    repeat_from_s: float
    repeat_period_s: float
    name: str = 'waypoints'

    def sample(self, stamp_ns: int) -> ReferenceSample:
        t = seconds(stamp_ns)
        if self.repeat_period_s > 0.0 and t > self.repeat_from_s:
            t = self.repeat_from_s + math.fmod(t - self.repeat_from_s, self.repeat_period_s)
        p = list(self.start_position_m)
        v = [0.0, 0.0, 0.0]
        a = [0.0, 0.0, 0.0]
        yaw, yaw_rate, yaw_accel = self.start_yaw_rad, 0.0, 0.0
        if self._legs is not None:
            return self._sample_legs(stamp_ns, t, p, v, a, yaw)
        previous_p, previous_yaw = self.start_position_m, self.start_yaw_rad
        for t_k, p_k, yaw_k in zip(self.times_s, self.positions_m, self.yaws_rad):
            s, ds, dds = smooth_step(t - t_k, self.transition_s)
            for i in range(3):
                step = p_k[i] - previous_p[i]
                p[i] += step * s
                v[i] += step * ds
                a[i] += step * dds
            dyaw = yaw_k - previous_yaw
            yaw += dyaw * s
            yaw_rate += dyaw * ds
            yaw_accel += dyaw * dds
            previous_p, previous_yaw = p_k, yaw_k
        return _sample(stamp_ns, p, v, a, yaw, yaw_rate, yaw_accel)

    def __post_init__(self) -> None:
        # Each leg's (start, position step, yaw step), for ``_sample_legs``; None when that
        # shortcut would not give sample()'s bits (a -0.0 start, a non-finite step).
        legs, previous_p, previous_yaw = [], self.start_position_m, self.start_yaw_rad
        for t_k, p_k, yaw_k in zip(self.times_s, self.positions_m, self.yaws_rad):
            legs.append((t_k, tuple(p_k[i] - previous_p[i] for i in range(3)), yaw_k - previous_yaw))
            previous_p, previous_yaw = p_k, yaw_k
        starts = (*self.start_position_m, self.start_yaw_rad)
        exact = (all(isinstance(x, float) and not (x == 0.0 and math.copysign(1.0, x) < 0.0)
                     for x in starts)
                 and all(math.isfinite(x) for _, step, dyaw in legs for x in (*step, dyaw)))
        object.__setattr__(self, '_legs', tuple(legs) if exact else None)

    def _sample_legs(self, stamp_ns: int, t: float, p: list, v: list, a: list,
                     yaw: float) -> ReferenceSample:
        """sample()'s sums without the terms that cannot change them: a leg not yet
        started adds step * 0.0 (+-0.0, a no-op on sums that start as floats other than
        -0.0, which a sum of such terms never becomes) and a finished one adds only
        step * 1.0 to the position."""
        yaw_rate = yaw_accel = 0.0
        duration = self.transition_s
        for t_k, step, dyaw in self._legs:
            since = t - t_k
            if since <= 0.0:
                continue
            if since >= duration:
                p[0] += step[0] * 1.0
                p[1] += step[1] * 1.0
                p[2] += step[2] * 1.0
                yaw += dyaw * 1.0
                continue
            s, ds, dds = smooth_step(since, duration)
            for i in range(3):
                p[i] += step[i] * s
                v[i] += step[i] * ds
                a[i] += step[i] * dds
            yaw += dyaw * s
            yaw_rate += dyaw * ds
            yaw_accel += dyaw * dds
        return _sample(stamp_ns, p, v, a, yaw, yaw_rate, yaw_accel)


@dataclass(frozen=True)
class AggressiveTrajectory(Trajectory):
    """Sec. 5.3: climb z = h sin(2 pi t / T) to h, hold, then a figure eight at h.

    Before ``hold_start_s``: x = y = 0, z = h sin(2 pi t / climb_period_s); until
    ``eight_start_s``: hover at h; then x = a (1 - cos(wx (t - t0))),
    y = b sin(wy (t - t0)), z = h, until ``duration_s``.
    """

    altitude_m: float
    climb_period_s: float
    hold_start_s: float
    eight_start_s: float
    x_amplitude_m: float
    y_amplitude_m: float
    x_rate_rad_s: float
    y_rate_rad_s: float
    duration_s: float
    yaw_rad: float
    name: str = 'aggressive'

    def sample(self, stamp_ns: int) -> ReferenceSample:
        t = seconds(stamp_ns)
        h = self.altitude_m
        if t < self.hold_start_s:
            w = 2.0 * math.pi / self.climb_period_s
            return _sample(stamp_ns, (0.0, 0.0, h * math.sin(w * t)),
                           (0.0, 0.0, h * w * math.cos(w * t)),
                           (0.0, 0.0, -h * w * w * math.sin(w * t)), self.yaw_rad)
        if t < self.eight_start_s:
            return _sample(stamp_ns, (0.0, 0.0, h), ZERO3, ZERO3, self.yaw_rad)
        tau = t - self.eight_start_s
        ax, wx = self.x_amplitude_m, self.x_rate_rad_s
        ay, wy = self.y_amplitude_m, self.y_rate_rad_s
        return _sample(stamp_ns,
                       (ax * (1.0 - math.cos(wx * tau)), ay * math.sin(wy * tau), h),
                       (ax * wx * math.sin(wx * tau), ay * wy * math.cos(wy * tau), 0.0),
                       (ax * wx * wx * math.cos(wx * tau), -ay * wy * wy * math.sin(wy * tau), 0.0),
                       self.yaw_rad)


@dataclass(frozen=True)
class Hover(Trajectory):
    position_m: tuple[float, float, float]
    yaw_rad: float
    duration_s: float
    name: str = 'hover'

    def sample(self, stamp_ns: int) -> ReferenceSample:
        return _sample(stamp_ns, self.position_m, ZERO3, ZERO3, self.yaw_rad)


@dataclass(frozen=True)
class Circle(Trajectory):
    """Climb to ``start_m`` (s5 over ``takeoff_s``), then circle through it, climbing at
    ``climb_rate_m_s`` (a helix when non-zero).

    The circle's centre is ``radius_m`` towards -x of ``start_m``. The angular rate ramps
    from 0 to 2 pi / period_s over ``ramp_s`` with the C1 polynomial 3u^2 - 2u^3, whose
    integral is closed-form, so position, velocity and acceleration stay consistent.
    """

    start_m: tuple[float, float, float]
    radius_m: float
    period_s: float
    climb_rate_m_s: float
    takeoff_s: float
    ramp_s: float
    circle_start_s: float
    duration_s: float
    name: str = 'circle'

    def sample(self, stamp_ns: int) -> ReferenceSample:
        t = seconds(stamp_ns)
        x0, y0, z0 = self.start_m
        s, ds, dds = smooth_step(t, self.takeoff_s)
        z, vz, az = z0 * s, z0 * ds, z0 * dds
        w = 2.0 * math.pi / self.period_s
        tau = t - self.circle_start_s
        if tau <= 0.0:
            phase = rate = accel = 0.0
        elif tau < self.ramp_s:
            u = tau / self.ramp_s
            phase = w * self.ramp_s * (u ** 3 - 0.5 * u ** 4)
            rate = w * (3.0 * u ** 2 - 2.0 * u ** 3)
            accel = w * (6.0 * u - 6.0 * u ** 2) / self.ramp_s
        else:
            phase = w * (0.5 * self.ramp_s + tau - self.ramp_s)
            rate, accel = w, 0.0
        r = self.radius_m
        c, sn = math.cos(phase), math.sin(phase)
        climb = self.climb_rate_m_s * max(tau, 0.0)
        climb_rate = self.climb_rate_m_s if tau > 0.0 else 0.0
        return _sample(stamp_ns,
                       (x0 + r * (c - 1.0), y0 + r * sn, z + climb),
                       (-r * sn * rate, r * c * rate, vz + climb_rate),
                       (-r * (c * rate * rate + sn * accel), r * (-sn * rate * rate + c * accel), az),
                       0.0)


# -- configuration -------------------------------------------------------------------

TRAJECTORY_TYPES = ('waypoints', 'aggressive', 'hover', 'circle')

_SPECS = {
    'waypoints': (
        Spec('start_position_m', 'float[]', 'reference before the first leg', 'm',
             low=-1e4, high=1e4, length=3),
        Spec('start_yaw_rad', 'float', 'yaw before the first leg', 'rad', low=-10.0, high=10.0),
        Spec('times_s', 'float[]', 'start time of each leg', 's', low=0.0, high=1e6),
        Spec('positions_m', 'float[]', 'end point of each leg, flattened x, y, z triples', 'm',
             low=-1e4, high=1e4),
        Spec('yaws_rad', 'float[]', 'yaw at the end of each leg', 'rad', low=-10.0, high=10.0),
        Spec('transition_s', 'float', 'duration of each smooth step', 's', low=0.0,
             low_open=True, high=1e6),
        Spec('duration_s', 'float', 'length of the run', 's', low=0.0, low_open=True, high=1e6),
        Spec('repeat_from_s', 'float', 'start of the repeated part', 's', low=0.0, high=1e6),
        Spec('repeat_period_s', 'float', 'period of the repeated part (0: no repeat)', 's',
             low=0.0, high=1e6),
    ),
    'aggressive': (
        Spec('altitude_m', 'float', 'altitude of the figure eight', 'm', low=0.0, high=1e3),
        Spec('climb_period_s', 'float', 'period of the sine whose quarter is the climb', 's',
             low=0.0, low_open=True, high=1e6),
        Spec('hold_start_s', 'float', 'end of the climb', 's', low=0.0, high=1e6),
        Spec('eight_start_s', 'float', 'start of the figure eight', 's', low=0.0, high=1e6),
        Spec('x_amplitude_m', 'float', 'x amplitude a of a (1 - cos(wx t))', 'm', low=0.0, high=1e3),
        Spec('y_amplitude_m', 'float', 'y amplitude b of b sin(wy t)', 'm', low=0.0, high=1e3),
        Spec('x_rate_rad_s', 'float', 'wx', 'rad/s', low=0.0, high=100.0),
        Spec('y_rate_rad_s', 'float', 'wy', 'rad/s', low=0.0, high=100.0),
        Spec('duration_s', 'float', 'length of the run', 's', low=0.0, low_open=True, high=1e6),
        Spec('yaw_rad', 'float', 'yaw held throughout', 'rad', low=-10.0, high=10.0),
    ),
    'hover': (
        Spec('position_m', 'float[]', 'point to hold', 'm', low=-1e4, high=1e4, length=3),
        Spec('yaw_rad', 'float', 'yaw to hold', 'rad', low=-10.0, high=10.0),
        Spec('duration_s', 'float', 'length of the run', 's', low=0.0, low_open=True, high=1e6),
    ),
    'circle': (
        Spec('start_m', 'float[]', 'point climbed to, where the circle starts', 'm',
             low=-1e4, high=1e4, length=3),
        Spec('radius_m', 'float', 'circle radius', 'm', low=0.0, low_open=True, high=1e3),
        Spec('period_s', 'float', 'time of one lap at full rate', 's', low=0.0, low_open=True,
             high=1e6),
        Spec('climb_rate_m_s', 'float', 'vertical speed while circling (helix)', 'm/s',
             low=-10.0, high=10.0),
        Spec('takeoff_s', 'float', 'duration of the smooth climb to the centre', 's',
             low=0.0, low_open=True, high=1e6),
        Spec('ramp_s', 'float', 'duration of the smooth spin-up of the rotation', 's',
             low=0.0, low_open=True, high=1e6),
        Spec('circle_start_s', 'float', 'start of the rotation', 's', low=0.0, high=1e6),
        Spec('duration_s', 'float', 'length of the run', 's', low=0.0, low_open=True, high=1e6),
    ),
}


def trajectory_names(params: Mapping[str, Any], where: str) -> tuple[str, ...]:
    return block_names(params, 'trajectories', where, 'trajectory')


def trajectory_from_params(name: str, params: Mapping[str, Any], where: str) -> Trajectory:
    """Trajectory ``name`` from ``trajectories.<name>.type`` and its fields; a field the
    block leaves out comes from ``trajectories.defaults.<type>.*``."""
    block = named_block(params, 'trajectories', name, where, 'trajectory')
    prefix = f'trajectories.{name}.'
    kind = Spec('type', 'str', 'trajectory type', choices=TRAJECTORY_TYPES).check(
        block.get(prefix + 'type'), where, prefix + 'type')
    block = named_block(params, 'trajectories', name, where, 'trajectory', defaults=f'{kind}.')
    block.pop(prefix + 'type')
    v = read_params(_SPECS[kind], block, where, prefix)
    if kind == 'waypoints':
        flat = v['positions_m']
        if len(flat) != 3 * len(v['times_s']) or len(v['yaws_rad']) != len(v['times_s']):
            raise ParameterError(
                f'{where}: {prefix}positions_m needs 3 values and {prefix}yaws_rad one value per '
                f'entry of {prefix}times_s ({len(v["times_s"])} legs)')
        if list(v['times_s']) != sorted(v['times_s']):
            raise ParameterError(f'{where}: {prefix}times_s must be increasing')
        legs = tuple(tuple(flat[3 * i:3 * i + 3]) for i in range(len(v['times_s'])))
        return SmoothWaypoints(v['start_position_m'], v['start_yaw_rad'], v['times_s'], legs,
                               v['yaws_rad'], v['transition_s'], v['duration_s'],
                               v['repeat_from_s'], v['repeat_period_s'], name=name)
    if kind == 'aggressive':
        return AggressiveTrajectory(name=name, **v)
    if kind == 'hover':
        return Hover(v['position_m'], v['yaw_rad'], v['duration_s'], name=name)
    return Circle(name=name, **v)


@dataclass(frozen=True)
class Shifted(Trajectory):
    """``base`` with every point moved by ``offset_m`` (a fleet's formation offset)."""

    base: Trajectory
    offset_m: tuple[float, float, float]

    @property
    def name(self) -> str:
        return self.base.name

    @property
    def duration_s(self) -> float:
        return self.base.duration_s

    def sample(self, stamp_ns: int) -> ReferenceSample:
        point = self.base.sample(stamp_ns)
        x, y, z = point.position_m
        ox, oy, oz = self.offset_m
        return dataclasses.replace(point, position_m=(x + ox, y + oy, z + oz))


def shifted(trajectory: Trajectory, offset_m) -> Trajectory:
    """``trajectory`` moved by ``offset_m``; itself when the offset is zero (so that a
    vehicle without one flies exactly the same numbers, the signs of zeros included)."""
    offset = tuple(float(o) for o in offset_m)
    return Shifted(trajectory, offset) if any(offset) else trajectory


def load_trajectory(name: str, files: Sequence[str | Path] | None = None,
                    node_fqn: str = '/trajectory_generator') -> Trajectory:
    files = list(files) if files else [config_path('trajectories.yaml')]
    where = ', '.join(str(f) for f in files)
    return trajectory_from_params(name, params_for_node(files, node_fqn), where)
