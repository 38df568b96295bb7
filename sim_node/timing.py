"""Timing statistics of the simulator's loop, in bounded memory.

A run may last hours (the soak is 10 minutes, 60,000 steps): keeping every sample, as the
first version did, grew the simulator by ~6 MB per 10 minutes. Each quantity is kept
as a histogram of fixed resolution instead (10 us; the command delay is a whole number
of physics periods and kept exactly), so memory is bounded by the number of distinct
bins, whatever the run's length. No ROS here.
"""
from __future__ import annotations

from collections import Counter

RESOLUTION_NS = 10_000          # 10 us
RANGE_NS = 10_000_000_000       # values beyond 10 s share the last bin (max stays exact)


class Histogram:
    """Quantiles, mean and maximum of non-negative durations (ns)."""

    def __init__(self, resolution_ns: int = RESOLUTION_NS, range_ns: int = RANGE_NS) -> None:
        self.resolution_ns = resolution_ns
        self._last_bin = range_ns // resolution_ns
        self._bins: Counter[int] = Counter()
        self.count = 0
        self.total_ns = 0
        self.max_ns = 0

    def add(self, value_ns: int) -> None:
        value_ns = max(0, int(value_ns))
        self._bins[min(value_ns // self.resolution_ns, self._last_bin)] += 1
        self.count += 1
        self.total_ns += value_ns
        self.max_ns = max(self.max_ns, value_ns)

    def quantile_ns(self, fraction: float) -> int:
        """The lower edge of the bin holding the ``fraction`` quantile (the sample of
        rank ``int(fraction * count)``, as the sorted-list version took)."""
        if not self.count:
            raise ValueError('no samples')
        rank = min(self.count - 1, int(fraction * self.count))
        seen = 0
        for index in sorted(self._bins):
            seen += self._bins[index]
            if seen > rank:
                return min(index * self.resolution_ns, self.max_ns)
        return self.max_ns

    def mean_ns(self) -> float:
        return self.total_ns / self.count if self.count else float('nan')

    @property
    def distinct_bins(self) -> int:
        return len(self._bins)


def _ms(ns: float) -> float:
    return ns / 1e6


class Intervals:
    """Intervals between successive events (wall ns), and their deviation from a period."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.intervals = Histogram()
        self.jitter = Histogram()
        self._last_ns: int | None = None

    def event(self, now_ns: int) -> None:
        if self._last_ns is not None:
            interval = now_ns - self._last_ns
            self.intervals.add(interval)
            self.jitter.add(abs(interval - self.period_ns))
        self._last_ns = now_ns


class StepTimes:
    """Lockstep: wall time per step publishing the state, and waiting for the motor
    command (the round trip through the graph); the first step is left out."""

    def __init__(self) -> None:
        self.publish = Histogram()
        self.wait = Histogram()
        self.steps = Intervals(0)
        self._recorded = 0

    def record(self, start_ns: int, publish_ns: int, wait_ns: int) -> None:
        self._recorded += 1
        if self._recorded == 1:
            return
        self.publish.add(publish_ns)
        self.wait.add(wait_ns)
        self.steps.event(start_ns)

    def summary(self) -> dict[str, float]:
        """Medians and percentiles in ms, and the mean step time."""
        if self._recorded < 3:
            return {}
        steps = self.steps.intervals
        return {'publish_ms_median': _ms(self.publish.quantile_ns(0.5)),
                'round_trip_ms_median': _ms(self.wait.quantile_ns(0.5)),
                'round_trip_ms_p99': _ms(self.wait.quantile_ns(0.99)),
                'round_trip_ms_max': _ms(self.wait.max_ns),
                'step_ms_median': _ms(steps.quantile_ns(0.5)),
                'step_ms_mean': _ms(steps.mean_ns())}

    def describe(self) -> str:
        t = self.summary()
        if not t:
            return 'no lockstep steps timed'
        return (f"per step: {t['step_ms_mean']:.3f} ms mean ({1e3 / t['step_ms_mean']:.0f} steps/s), "
                f"odometry publish {t['publish_ms_median']:.3f} ms median, round trip to the "
                f"motor command {t['round_trip_ms_median']:.3f} ms median, "
                f"{t['round_trip_ms_p99']:.3f} ms p99, {t['round_trip_ms_max']:.1f} ms max")


class PeriodJitter:
    """Real-time mode: how regular the loop is, in wall time, and how late the commands
    act. ``step`` intervals are the simulator's own pacing; ``command`` intervals are
    those between motor command arrivals, i.e. the period of the control loop as the
    vehicle sees it; ``command_delay`` is the sim time from the odometry a command was
    computed from to the instant it took effect (the inner loop's delay, which decides
    its stability: ``benchmarks/delay_margin.py``)."""

    def __init__(self, period_ns: int) -> None:
        self.step = Intervals(period_ns)
        self.command = Intervals(period_ns)
        self.command_delay = Histogram(resolution_ns=1)   # whole physics periods: exact

    def step_started(self, now_ns: int) -> None:
        self.step.event(now_ns)

    def command_arrived(self, now_ns: int) -> None:
        self.command.event(now_ns)

    def command_applied(self, delay_ns: int) -> None:
        self.command_delay.add(delay_ns)

    def summary(self) -> dict[str, float]:
        out = {}
        for name, series in (('step', self.step), ('command', self.command)):
            if not series.intervals.count:
                continue
            out[f'{name}_period_ms_median'] = _ms(series.intervals.quantile_ns(0.5))
            out[f'{name}_jitter_ms_median'] = _ms(series.jitter.quantile_ns(0.5))
            out[f'{name}_jitter_ms_p99'] = _ms(series.jitter.quantile_ns(0.99))
            out[f'{name}_jitter_ms_max'] = _ms(series.jitter.max_ns)
        delay = self.command_delay
        if delay.count:
            out['command_delay_ms_median'] = _ms(delay.quantile_ns(0.5))
            out['command_delay_ms_p99'] = _ms(delay.quantile_ns(0.99))
            out['command_delay_ms_max'] = _ms(delay.max_ns)
        return out
