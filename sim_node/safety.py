"""Where a run must end: the vehicle outside the geofence or tilted past a limit.

The simulator checks the true state after every control period (node and in-process
engine alike) and ends the run with the reason, so a diverging controller gives a clear
"left the geofence at t = ..." instead of numbers from a vehicle that is no longer
flying the experiment. No ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from numba import njit

from fmfc_ros.model.scalar import py_max, py_min
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec, read_params

SAFETY_SPECS = (
    Spec('safety.geofence_min_m', 'float[]', 'lower corner of the allowed box (world, ENU)', 'm',
         low=-1.0e6, high=1.0e6, length=3),
    Spec('safety.geofence_max_m', 'float[]', 'upper corner of the allowed box (world, ENU)', 'm',
         low=-1.0e6, high=1.0e6, length=3),
    Spec('safety.max_tilt_rad', 'float', 'largest angle between the body z axis and the '
         'vertical', 'rad', low=0.0, low_open=True, high=math.pi),
)


@njit(cache=True)
def tilt_rad(w, x, y, z):
    """Angle between the body z axis and the vertical (inf for a non-finite quaternion)."""
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)   # R[2, 2]: body z against world z
    if math.isfinite(w) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
        return math.acos(py_max(-1.0, py_min(1.0, cos_tilt)))
    return math.inf


@njit(cache=True)
def outside(px, py, pz, w, x, y, z, fence_min, fence_max, max_tilt_rad):
    """The state is outside the geofence or tilted past the limit (NaN is outside)."""
    if not (fence_min[0] <= px and px <= fence_max[0] and fence_min[1] <= py
            and py <= fence_max[1] and fence_min[2] <= pz and pz <= fence_max[2]):
        return True
    return not tilt_rad(w, x, y, z) <= max_tilt_rad


@dataclass(frozen=True)
class SafetyLimits:
    geofence_min_m: tuple[float, float, float]
    geofence_max_m: tuple[float, float, float]
    max_tilt_rad: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'SafetyLimits':
        v = read_params(SAFETY_SPECS, params, where, allow_unknown=True)
        low, high = tuple(v['safety.geofence_min_m']), tuple(v['safety.geofence_max_m'])
        if any(a >= b for a, b in zip(low, high)):
            raise ParameterError(f'{where}: parameter \'safety.geofence_min_m\' = {list(low)} must '
                                 f'be below \'safety.geofence_max_m\' = {list(high)} on every axis')
        return cls(low, high, v['safety.max_tilt_rad'])

    def violation(self, position_m: Sequence[float], orientation_wxyz: Sequence[float]) -> str | None:
        """Why the state is outside the limits, or None."""
        for axis, p, low, high in zip('xyz', position_m, self.geofence_min_m, self.geofence_max_m):
            if not low <= p <= high:   # also catches NaN
                return (f'left the geofence: {axis} = {p:.3f} m outside [{low:g}, {high:g}] m '
                        '(safety.geofence_min_m / safety.geofence_max_m)')
        w, x, y, z = orientation_wxyz
        tilt = tilt_rad(float(w), float(x), float(y), float(z))
        if not tilt <= self.max_tilt_rad:
            return (f'tilted {tilt:.3f} rad past the limit {self.max_tilt_rad:g} rad '
                    '(safety.max_tilt_rad)')
        return None
