"""The separation monitor of a fleet: one world, no collision physics, so two vehicles
closer than ``safety.min_separation_m`` end the run, naming the pair, the distance and
the time (the simulator and the engine's fleet both ask it after every control period).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from fmfc_ros.model.samples import seconds
from fmfc_ros.params.spec import Spec, read_params

SEPARATION_SPECS = (
    Spec('safety.min_separation_m', 'float', 'a fleet: two vehicles closer than this (centre '
         'to centre) end the run; 0 disables the check', 'm', low=0.0, high=1e3),
)


@dataclass(frozen=True)
class SeparationMonitor:
    min_separation_m: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'SeparationMonitor':
        return cls(read_params(SEPARATION_SPECS, params, where,
                               allow_unknown=True)['safety.min_separation_m'])

    def closest_pair(self, positions_m: Sequence[Sequence[float]]) -> tuple[int, int, float] | None:
        """The indices and distance of the closest two of ``positions_m`` (None for fewer
        than two)."""
        best = None
        for i in range(len(positions_m)):
            for j in range(i + 1, len(positions_m)):
                d = math.dist(positions_m[i], positions_m[j])
                if best is None or d < best[2]:
                    best = (i, j, d)
        return best

    def violation(self, names: Sequence[str], positions_m: Sequence[Sequence[float]],
                  stamp_ns: int) -> str | None:
        """Why the run must end (the closest pair, if closer than the minimum), or None."""
        if self.min_separation_m <= 0.0:
            return None
        pair = self.closest_pair(positions_m)
        if pair is None or pair[2] >= self.min_separation_m:
            return None
        i, j, d = pair
        return (f'vehicles {names[i]} and {names[j]} {d:.3f} m apart at t = {seconds(stamp_ns):.3f} s, '
                f'closer than safety.min_separation_m = {self.min_separation_m:g} m')
