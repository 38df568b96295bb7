"""When a node missing from the graph counts as gone (the lockstep simulator's check).

DDS drops a participant whose announcements stop arriving for its lease (2 s in
config/fastdds.xml, announced every 0.5 s), so a killed node leaves the graph after about
a lease. A live participant whose announcements are late for a lease (its process or
the reader's starved on a loaded machine) is dropped too, and comes back with its next
announcement. One graph query cannot tell the two apart; a node missing from every
query for ``absent_for_s`` can.

No ROS here: the simulator passes in the names its graph query did not find.
"""
from __future__ import annotations

from typing import Iterable


class AbsenceWatch:
    """Names missing from every check of the last ``absent_for_s`` seconds.

    One watch covers one wait: a node seen again, or a new wait, starts its count anew.
    """

    def __init__(self, absent_for_s: float):
        if not absent_for_s > 0.0:
            raise ValueError(f'absent_for_s must be > 0 s, got {absent_for_s!r}')
        self.absent_for_s = float(absent_for_s)
        self._missing_since_s: dict[str, float] = {}

    def gone(self, missing: Iterable[str], now_s: float) -> list[str]:
        """The names of ``missing`` (this check's) that every check since
        ``now_s - absent_for_s`` also missed, in the order given."""
        missing = list(missing)
        self._missing_since_s = {name: self._missing_since_s.get(name, now_s)
                                 for name in missing}
        return [name for name in missing
                if now_s - self._missing_since_s[name] >= self.absent_for_s]
