"""Tracking metrics of Sec. 5.2: ISE and ISCI, plus RMS and maximum error per axis.

    ISE  = integral (e_x^2 + e_y^2 + e_z^2) dt   on the true position
    ISCI = integral u1^2 dt                       u1 the commanded collective thrust (N)

Both are sums over the control samples, each sample standing for one control period
(left Riemann sum). One implementation serves the engine, the metrics_recorder node and
offline bag analysis; feeding it the same samples in the same order gives the same
bits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit


@njit(cache=True)
def add_sample(sums, px, py, pz, rx, ry, rz, thrust_n):
    """One control sample into ``sums``: squared error per axis (0-2), largest |error| per
    axis (3-5), squared thrust (6). The engine's both loops and the recorder add through
    this."""
    for k in range(3):
        e = (px if k == 0 else (py if k == 1 else pz)) - (rx if k == 0 else (ry if k == 1 else rz))
        sums[k] += e * e
        if abs(e) > sums[3 + k]:
            sums[3 + k] = abs(e)
    sums[6] += thrust_n * thrust_n


@dataclass(frozen=True)
class MetricsResult:
    ise: float
    isci: float
    rms_error_m: tuple[float, float, float]
    max_abs_error_m: tuple[float, float, float]
    samples: int
    duration_s: float
    last_stamp_ns: int

    def as_dict(self) -> dict[str, Any]:
        return {'ise': self.ise, 'isci': self.isci, 'rms_error_m': list(self.rms_error_m),
                'max_abs_error_m': list(self.max_abs_error_m), 'samples': self.samples,
                'duration_s': self.duration_s, 'last_stamp_ns': self.last_stamp_ns}


class TrackingMetrics:
    """Accumulates samples taken every ``period_s`` seconds, in stamp order."""

    def __init__(self, period_s: float) -> None:
        if not (period_s > 0.0 and math.isfinite(period_s)):
            raise ValueError(f'metrics period_s = {period_s!r} must be a positive finite number')
        self.period_s = float(period_s)
        self.sums = np.zeros(7)   # see add_sample
        self._n = 0
        self._last_stamp_ns: int | None = None

    def add(self, stamp_ns: int, position_m, reference_m, thrust_n: float) -> None:
        """One control sample; stamps must increase (a repeated stamp is a caller's bug)."""
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            raise ValueError(f'metrics sample at {stamp_ns} ns is not after {self._last_stamp_ns} ns')
        add_sample(self.sums, float(position_m[0]), float(position_m[1]), float(position_m[2]),
                   float(reference_m[0]), float(reference_m[1]), float(reference_m[2]),
                   float(thrust_n))
        self._n += 1
        self._last_stamp_ns = stamp_ns

    @property
    def samples(self) -> int:
        return self._n

    def result(self) -> MetricsResult:
        dt = self.period_s
        n = max(self._n, 1)
        sum_sq, max_abs, sum_u1_sq = self.sums[0:3].tolist(), self.sums[3:6].tolist(), float(self.sums[6])
        ise = (sum_sq[0] + sum_sq[1] + sum_sq[2]) * dt
        return MetricsResult(
            ise=ise,
            isci=sum_u1_sq * dt,
            rms_error_m=tuple(math.sqrt(s / n) for s in sum_sq),
            max_abs_error_m=tuple(max_abs),
            samples=self._n,
            duration_s=self._n * dt,
            last_stamp_ns=self._last_stamp_ns if self._last_stamp_ns is not None else -1,
        )


def compute_metrics(period_s: float, samples) -> MetricsResult:
    """Metrics of an iterable of (stamp_ns, position, reference, thrust) in stamp order."""
    metrics = TrackingMetrics(period_s)
    for stamp_ns, position, reference, thrust in samples:
        metrics.add(stamp_ns, position, reference, thrust)
    return metrics.result()


class StampedMetrics:
    """Metrics from the graph's own messages, as the metrics_recorder pairs them.

    Ground truth, the reference in force (a ReferenceQueue fed with every trajectory and
    pose message, exactly as the position controller queues them) and the commanded
    thrust are paired by stamp and added in stamp order. A stamp's thrust is final when
    its command arrived, or when a later one did (the controller skipped that odometry, as
    it may in real time): the vehicle then flew on the previous command, held, and that
    is the thrust counted. With ``reference_stream`` a stamp also waits until the
    reference queue covers it. The online recorder and ``fmfc bag metrics`` feed this
    class the same messages in the same order and get the same bits.
    """

    def __init__(self, period_s: float, reference_stream: bool = True) -> None:
        from fmfc_ros.model.reference_queue import ReferenceQueue
        self.metrics = TrackingMetrics(period_s)
        self._period_ns = int(round(period_s * 1e9))
        self.queue = ReferenceQueue()
        self.reference_stream = reference_stream
        self._truth: dict[int, tuple[float, float, float]] = {}
        self._thrust: dict[int, float] = {}
        self._held_thrust = 0.0
        self.last_stamp_ns = -1          # the last sample added
        self.consumed_stamp_ns = -1      # the last stamp taken (added or without a reference)
        self.held_thrust_samples = 0
        self.final: dict[str, list[float]] = {}
        #: Inputs refused for non-finite or absurd values (they would poison every later
        #: figure: one 1e200 m error squared is already infinite).
        self.refused = {'ground_truth': 0, 'reference': 0, 'thrust': 0}

    def ground_truth(self, stamp_ns: int, position_m) -> list[int]:
        if stamp_ns % self._period_ns:
            return []  # ground truth between control instants: no command goes with it
        if not all(_plausible(v) for v in position_m):
            self.refused['ground_truth'] += 1
            return []
        self._truth[stamp_ns] = tuple(position_m)
        return self._advance()

    def references(self, samples) -> list[int]:
        samples = list(samples)
        if not all(_plausible(v) for s in samples for v in s.position_m):
            self.refused['reference'] += 1
            return []
        self.queue.push(samples)
        return self._advance()

    def thrust(self, stamp_ns: int, thrust_n: float) -> list[int]:
        if not _plausible(thrust_n):
            self.refused['thrust'] += 1
            return []
        self._thrust[stamp_ns] = thrust_n
        return self._advance()

    def _advance(self) -> list[int]:
        """Add every sample whose inputs are final; returns the stamps consumed (a stamp
        with no reference in force yet, before a user's first set point, is consumed but
        not added)."""
        consumed = []
        while self._truth:
            stamp = min(self._truth)
            thrust = self._thrust.get(stamp)
            if thrust is None:
                if not any(s > stamp for s in self._thrust):
                    break
                thrust = self._held_thrust
                self.held_thrust_samples += 1
            if self.reference_stream and not self.queue.covers(stamp):
                break
            ref = self.queue.at(stamp)
            position = self._truth.pop(stamp)
            self._thrust.pop(stamp, None)
            if stamp <= self.consumed_stamp_ns:
                continue   # a repeat of a stamp already taken
            self.consumed_stamp_ns = stamp
            consumed.append(stamp)
            if ref is not None:
                self.metrics.add(stamp, position, ref.position_m, thrust)
                self.last_stamp_ns = stamp
                self.final = {'final_position_m': list(position),
                              'final_reference_m': list(ref.position_m)}
            self._held_thrust = thrust
        for stamp in [s for s in self._thrust if s <= self.consumed_stamp_ns]:
            del self._thrust[stamp]
        return consumed

    def summary(self) -> dict[str, Any]:
        return {**self.metrics.result().as_dict(), **self.final,
                'held_thrust_samples': self.held_thrust_samples,
                'refused_non_finite': dict(self.refused)}


#: Largest magnitude a position (m) or thrust (N) may have to enter the metrics.
PLAUSIBLE_LIMIT = 1.0e6


def _plausible(value: float) -> bool:
    return math.isfinite(value) and abs(value) <= PLAUSIBLE_LIMIT
