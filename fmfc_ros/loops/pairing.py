"""Pairing a node's inputs by stamp, as the lockstep loop needs and real time tolerates.

A controller runs once per odometry sample, with the other input *for that stamp* (the
reference in force, or the command computed from it). When that input is late it waits,
up to ``timeout_s`` of wall time, and then goes on with the latest one it has (held, as
on a vehicle), so a dead upstream node slows the loop down but never freezes it.

Newer samples that arrive while one waits within its time queue behind it and are taken
in order: a newer sample does not cut a wait short. In the graph's lockstep that never
happens (the simulator sends the next sample only after this one's command), but a bag
played back can hold a sample's reference after the next sample (the recorder, another
reader, received them so), and each instant must still be flown. Once the waiting sample
is overdue, a newer one replaces it and everything queued (real time: the newest
measurement wins; the wait still counts from the oldest unprocessed sample, or it would
never end with the partner dead).
"""
from __future__ import annotations

import time
from collections import deque
from typing import Any, Callable, Generic, Mapping, TypeVar

from fmfc_ros.model.samples import OdometrySample
from fmfc_ros.params.spec import Spec, read_params

INPUT_TIMEOUT_SPEC = Spec('input_timeout_s', 'float', 'wall time to wait for a late input '
                          'before going on with the last one', 's', low=0.0, low_open=True,
                          high=3600.0)


def input_timeout_s(params: Mapping[str, Any], where: str) -> float:
    """``input_timeout_s``: how long a sample waits for its partner input."""
    return read_params((INPUT_TIMEOUT_SPEC,), params, where, allow_unknown=True)['input_timeout_s']

T = TypeVar('T')


class StampedPairing(Generic[T]):
    """Holds odometry until its partner input is ready or overdue (oldest first)."""

    def __init__(self, ready: Callable[[int], bool], timeout_s: float) -> None:
        self._ready = ready
        self.timeout_s = timeout_s
        self.pending: OdometrySample | None = None
        self._since = 0.0
        #: (sample, arrival time) queued behind ``pending`` while it waits within its time
        self.queued: deque[tuple[OdometrySample, float]] = deque()
        self.last_stamp_ns: int | None = None
        self._last: OdometrySample | None = None

    def _newest(self) -> OdometrySample | None:
        return self.queued[-1][0] if self.queued else self.pending

    def offer(self, odom: OdometrySample) -> str | None:
        """Queue an odometry sample; returns a reason if it is refused (not newer). A
        repeat of the sample just processed or of the newest waiting (a latched publisher
        sending its last sample again to a new subscriber) is ignored without a reason."""
        if (odom == self.pending or any(odom == q for q, _ in self.queued)
                or (odom.stamp_ns == self.last_stamp_ns and odom == self._last)):
            return None
        newest = self._newest()
        if self.last_stamp_ns is not None and odom.stamp_ns <= self.last_stamp_ns:
            return (f'odometry stamp {odom.stamp_ns} ns is not after the last one processed '
                    f'({self.last_stamp_ns} ns)')
        if newest is not None and odom.stamp_ns <= newest.stamp_ns:
            return f'odometry stamp {odom.stamp_ns} ns is not after the pending one'
        now = time.monotonic()
        if self.pending is None:
            self._since = now
            self.pending = odom
        elif now - self._since >= self.timeout_s:
            self.pending = odom        # overdue: the newest wins, the wait goes on counting
            self.queued.clear()
        else:
            self.queued.append((odom, now))
        return None

    def answered(self, odom: OdometrySample) -> bool:
        """``odom`` is the sample last processed, arriving again: in lockstep the simulator
        sends an instant's odometry again while that instant's motor command is late."""
        return self._last is not None and odom == self._last

    def take(self) -> tuple[OdometrySample | None, bool]:
        """(odometry to process now, whether its partner was overdue), or (None, False).
        Call again after processing: the next queued sample may be ready too."""
        odom = self.pending
        if odom is None:
            return None, False
        if self._ready(odom.stamp_ns):
            overdue = False
        elif time.monotonic() - self._since >= self.timeout_s:
            overdue = True
        else:
            return None, False
        self.pending = None
        if self.queued:
            self.pending, self._since = self.queued.popleft()
        self.last_stamp_ns = odom.stamp_ns
        self._last = odom
        return odom, overdue
