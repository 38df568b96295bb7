"""Real-time pacing: which sim instant the wall clock has reached.

In real-time mode the plant is integrated up to the wall clock's instant whenever a motor
command arrives, and the new command applies from there, as a motor controller takes a
new set-point when it arrives (Gazebo does the same at its physics rate). Integrating a
whole control period ahead and applying the next command only at the next period, as a
naive loop does, adds a full period of delay to the inner loop; the closed loop
tolerates 18 ms of delay in all with FiPD and iPD, 28 ms with Fuzzy PID
(``benchmarks/delay_margin.py``), so that period plus the graph's own latency was enough
to flip the vehicle on a loaded machine.

When the simulator itself falls further behind the wall clock than ``max_lag_ns`` of sim
time, the lost time is given up (the sim clock slips, as Gazebo runs below real time when
it cannot keep up) instead of integrating a burst of steps the controllers never see in
time. No ROS here.
"""
from __future__ import annotations

import math

from fmfc_ros.model.samples import NS_PER_S


class WallClockPacer:
    """Maps wall time (s, monotonic) to sim time (ns, whole multiples of
    ``resolution_ns``), ``real_time_factor`` sim seconds per wall second."""

    def __init__(self, start_wall_s: float, real_time_factor: float, resolution_ns: int,
                 max_lag_ns: int) -> None:
        if not real_time_factor > 0.0 or not math.isfinite(real_time_factor):
            raise ValueError(f'real_time_factor = {real_time_factor}: must be > 0 and finite')
        if resolution_ns <= 0 or max_lag_ns < 0:
            raise ValueError(f'resolution_ns = {resolution_ns} must be > 0 and max_lag_ns = '
                             f'{max_lag_ns} >= 0')
        self.real_time_factor = real_time_factor
        self.resolution_ns = int(resolution_ns)
        self.max_lag_ns = int(max_lag_ns)
        self._origin_wall_s = start_wall_s
        #: Sim time given up because the simulator was late (ns), and how often.
        self.slipped_ns = 0
        self.slips = 0

    def deadline_s(self, stamp_ns: int) -> float:
        """The wall time at which sim time reaches ``stamp_ns``."""
        return self._origin_wall_s + stamp_ns / NS_PER_S / self.real_time_factor

    def sim_now_ns(self, now_wall_s: float) -> int:
        """The latest whole physics instant the wall clock has reached."""
        elapsed_ns = (now_wall_s - self._origin_wall_s) * self.real_time_factor * NS_PER_S
        return max(0, math.floor(elapsed_ns / self.resolution_ns)) * self.resolution_ns

    def lag_ns(self, stamp_ns: int, now_wall_s: float) -> int:
        """How far (sim ns) the wall clock is past ``stamp_ns``; <= 0 when not late."""
        return round((now_wall_s - self.deadline_s(stamp_ns)) * self.real_time_factor * NS_PER_S)

    def slip_if_late(self, stamp_ns: int, now_wall_s: float) -> int:
        """If the wall clock is more than ``max_lag_ns`` past ``stamp_ns``, move the origin
        so that ``stamp_ns`` is due now; returns the sim time given up (ns)."""
        lag = self.lag_ns(stamp_ns, now_wall_s)
        if lag <= self.max_lag_ns:
            return 0
        self._origin_wall_s += lag / NS_PER_S / self.real_time_factor
        self.slipped_ns += lag
        self.slips += 1
        return lag
