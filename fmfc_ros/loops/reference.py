"""The reference loop: which references the trajectory generator publishes at each tick of
/clock (the trajectory_generator node calls it; the engine samples the same trajectory at
each control instant).

At each tick t it gives the points of every control instant up to t + ``lookahead_periods``
control periods that it has not given yet (each once), so that the position controller has
the reference before the odometry it goes with. ``window`` is what a subscriber that
matches later needs at once (a controller restarted mid-run): every point already given
that is not past.
"""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.samples import ReferenceSample
from fmfc_ros.model.trajectories import Trajectory, shifted, trajectory_from_params
from fmfc_ros.params.spec import Spec, read_params

REFERENCE_LOOP_SPECS = (
    Spec('trajectory', 'str', 'trajectory to fly, from trajectories.names'),
    Spec('lookahead_periods', 'int', 'control periods published ahead of /clock', '',
         low=0, high=1000),
    Spec('trajectory_offset_m', 'float[]', 'added to every point of the trajectory (a fleet\'s '
         'formation offset)', 'm', low=-1e4, high=1e4, length=3),
)


def reference_trajectory(params: Mapping[str, Any], where: str, name: str | None = None) -> Trajectory:
    """The trajectory a trajectory generator's parameters give (``name`` or its
    ``trajectory``), moved by ``trajectory_offset_m``: the generator and the engine alike."""
    values = read_params(REFERENCE_LOOP_SPECS, params, where, allow_unknown=True)
    return shifted(trajectory_from_params(name or values['trajectory'], params, where),
                   values['trajectory_offset_m'])


class ReferenceLoop:
    """One trajectory, given out ahead of the clock (see the module docstring)."""

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        self.where = where
        self.period_ns = control_period_ns(params, where)
        values = read_params(REFERENCE_LOOP_SPECS, params, where, allow_unknown=True)
        self.trajectory = reference_trajectory(params, where)
        self.lookahead = values['lookahead_periods']
        self._next_tick = 0          # first control instant not given yet
        self._tick = 0               # the control instant of the last clock tick

    def tick(self, now_ns: int) -> list[ReferenceSample]:
        """The points to publish at clock ``now_ns``, oldest first."""
        tick = now_ns // self.period_ns
        if tick < self._next_tick - self.lookahead - 1:
            self._next_tick = tick   # time went back (a replay restarted): start over
        self._tick = tick
        out = []
        while self._next_tick <= tick + self.lookahead:
            out.append(self.trajectory.sample(self._next_tick * self.period_ns))
            self._next_tick += 1
        return out

    def window(self) -> list[ReferenceSample]:
        """The points already given that are not past: the tick's and those ahead."""
        return [self.trajectory.sample(k * self.period_ns)
                for k in range(self._tick, self._next_tick)]

    def reconfigure(self, params: Mapping[str, Any]) -> None:
        """Fly the trajectory ``params`` name from the next tick on (checked first)."""
        name = read_params(REFERENCE_LOOP_SPECS, params, self.where, allow_unknown=True)['trajectory']
        self.trajectory = reference_trajectory(params, self.where, name)
