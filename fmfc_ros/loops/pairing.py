"""Pairing a node's inputs by stamp, as the lockstep loop needs and real time tolerates.

A controller runs once per odometry sample, with the other input *for that stamp* (the
reference in force, or the command computed from it). When that input is late it waits,
up to ``timeout_s`` of wall time, and then goes on with the latest one it has (held, as
on a vehicle), so a dead upstream node slows the loop down but never freezes it.
"""
from __future__ import annotations

import time
from typing import Callable, Generic, TypeVar

from fmfc_ros.samples import OdometrySample

T = TypeVar('T')


class StampedPairing(Generic[T]):
    """Holds the newest odometry until its partner input is ready or overdue."""

    def __init__(self, ready: Callable[[int], bool], timeout_s: float) -> None:
        self._ready = ready
        self.timeout_s = timeout_s
        self.pending: OdometrySample | None = None
        self._since = 0.0
        self.last_stamp_ns: int | None = None
        self._last: OdometrySample | None = None

    def offer(self, odom: OdometrySample) -> str | None:
        """Queue an odometry sample; returns a reason if it is refused (not newer). A
        repeat of the sample just processed or pending (a latched publisher sending its
        last sample again to a new subscriber) is ignored without a reason."""
        if odom == self.pending or (odom.stamp_ns == self.last_stamp_ns and odom == self._last):
            return None
        if self.last_stamp_ns is not None and odom.stamp_ns <= self.last_stamp_ns:
            return (f'odometry stamp {odom.stamp_ns} ns is not after the last one processed '
                    f'({self.last_stamp_ns} ns)')
        if self.pending is not None and odom.stamp_ns <= self.pending.stamp_ns:
            return f'odometry stamp {odom.stamp_ns} ns is not after the pending one'
        if self.pending is None:
            # The wait counts from the oldest unprocessed sample: a newer one replacing it
            # (real time, partner dead) must not restart the wait, or it never ends.
            self._since = time.monotonic()
        self.pending = odom
        return None

    def answered(self, odom: OdometrySample) -> bool:
        """``odom`` is the sample last processed, arriving again: in lockstep the simulator
        sends an instant's odometry again while that instant's motor command is late."""
        return self._last is not None and odom == self._last

    def take(self) -> tuple[OdometrySample | None, bool]:
        """(odometry to process now, whether its partner was overdue), or (None, False)."""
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
        self.last_stamp_ns = odom.stamp_ns
        self._last = odom
        return odom, overdue
