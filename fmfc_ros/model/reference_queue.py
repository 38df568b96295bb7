"""Trajectory points waiting for their time, as RotorS's position controller queues them.

Every point is for an absolute time (message stamp + time_from_start). A newly received
trajectory replaces the queued points from its first point's time on and keeps earlier
ones; the reference at time t is the latest point at or before t (held until the next).
A set point (command/pose) is a one-point trajectory.
"""
from __future__ import annotations

import bisect

from fmfc_ros.model.samples import ReferenceSample


class ReferenceQueue:
    def __init__(self, max_points: int = 100_000) -> None:
        self._times: list[int] = []
        self._points: list[ReferenceSample] = []
        self._max_points = max_points

    def __len__(self) -> int:
        return len(self._points)

    def push(self, points: list[ReferenceSample]) -> None:
        """Queue points (in increasing time) of one trajectory message."""
        if not points:
            return
        start = bisect.bisect_left(self._times, points[0].stamp_ns)
        del self._times[start:], self._points[start:]
        for p in points:
            self._times.append(p.stamp_ns)
            self._points.append(p)
        overflow = len(self._points) - self._max_points
        if overflow > 0:
            del self._times[:overflow], self._points[:overflow]

    def at(self, stamp_ns: int) -> ReferenceSample | None:
        """The point in force at ``stamp_ns``; older points are dropped."""
        i = bisect.bisect_right(self._times, stamp_ns) - 1
        if i < 0:
            return None
        if i > 0:
            del self._times[:i], self._points[:i]
        return self._points[0]

    def ahead(self, stamp_ns: int) -> list[ReferenceSample]:
        """The queued points after ``stamp_ns``, in time order (the queue is unchanged)."""
        return self._points[bisect.bisect_right(self._times, stamp_ns):]

    def covers(self, stamp_ns: int) -> bool:
        """True when a point at or after ``stamp_ns`` is queued (no more can be in force)."""
        return bool(self._times) and self._times[-1] >= stamp_ns

    @property
    def last_stamp_ns(self) -> int | None:
        return self._times[-1] if self._times else None
