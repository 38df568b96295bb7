"""Control allocation (paper eq. 11 for the "+" quadrotor): thrust and torques to rotor speeds.

With rotor thrusts T_i = C_f,i omega_i^2 at hub positions (x_i, y_i) and spin directions
s_i (+1 counter-clockwise), the plant produces (``VehicleParams.allocation_matrix``)

    u1 = sum T_i,   u2 = sum y_i T_i,   u3 = -sum x_i T_i,   u4 = -sum s_i C_m,i T_i

which for the "+" quadrotor is u2 = l (T_left - T_right), u3 = l (T_back - T_front) and,
with RotorS's directions, u4 = C_m (T_front + T_back - T_left - T_right). The mixer
inverts this matrix with the controller's own (nominal) vehicle: exactly for four rotors,
and for more with the pseudo-inverse, the least-squares-smallest thrusts that give
(u1..u4), as RotorS's controllers do (its allocation in squared speeds differs only by
the common C_f). It clips each thrust to what a rotor can give (0 .. C_f,i omega_max^2)
and returns omega_i = sqrt(T_i / C_f,i).

When a rotor would leave that range the torques keep priority (``desaturate``): the
collective gives way at the top; at the bottom it may rise, but the total thrust by at
most ``max_collective_boost_n`` above what was asked (above zero if less was asked), and
the torques give way beyond that.
An unbounded rise keeps every torque but can fly the vehicle away: with it, Fuzzy PID
climbed out of the 30 m geofence with 18 ms of command delay, and the bound brought its
delay margin back from 17 to 27 ms (that the delayed torques kept rotors at the bottom
is inferred from this, docs/graph.md).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fmfc_ros.model.scalar import py_max, py_min
from fmfc_ros.model.vehicle import VehicleParams


@njit(cache=True)
def rotor_thrusts_into(thrust_n, t0, t1, t2, inverse, out):
    """Per-rotor thrusts (N) realising (u1, u2, u3, u4) = (thrust, t0, t1, t2), unclipped."""
    for i in range(inverse.shape[0]):
        out[i] = inverse[i, 0] * thrust_n + inverse[i, 1] * t0 + inverse[i, 2] * t1 + inverse[i, 3] * t2


@njit(cache=True)
def desaturate_in_place(thrusts, top, boost_n):
    """``Mixer.desaturate`` on an array of per-rotor thrusts."""
    n = thrusts.shape[0]
    total = 0.0
    for i in range(n):
        total += thrusts[i]
    mean = total / n
    diff = np.empty(n)
    for i in range(n):
        diff[i] = thrusts[i] - mean
    low, high = diff[0], diff[0]
    for i in range(1, n):
        low = py_min(low, diff[i])
        high = py_max(high, diff[i])
    span = high - low
    if span > top:
        scale = top / span
        for i in range(n):
            diff[i] = diff[i] * scale
        low, high = low * scale, high * scale
    ceiling = py_max(mean, 0.0) + boost_n / n
    collective = py_min(py_max(mean, py_min(-low, ceiling)), top - high)
    if collective + low < 0.0:   # the boost is not enough: the torques give way together
        scale = py_max(collective, 0.0) / -low
        for i in range(n):
            diff[i] = diff[i] * scale
    for i in range(n):
        thrusts[i] = collective + diff[i]


@njit(cache=True)
def mixer_speeds(thrust_n, t0, t1, t2, inverse, cf, top, boost_n, speeds):
    """Rotor speeds (rad/s) into ``speeds`` for the collective thrust and body torques
    (t0, t1, t2): the allocation's inverse, ``desaturate`` when a rotor would leave
    0 .. ``top`` N, each rotor's speed from its clipped thrust."""
    n = inverse.shape[0]
    thrusts = speeds   # the thrusts first, then each rotor's speed in its place
    rotor_thrusts_into(thrust_n, t0, t1, t2, inverse, thrusts)
    for i in range(n):
        t = thrusts[i]
        if not (0.0 <= t and t <= top):
            desaturate_in_place(thrusts, top, boost_n)
            break
    for i in range(n):
        speeds[i] = math.sqrt(py_min(py_max(thrusts[i], 0.0), top) / cf[i])


class Mixer:
    def __init__(self, vehicle: VehicleParams, max_collective_boost_n: float = math.inf) -> None:
        self.allocation = vehicle.allocation_matrix()
        self.rotor_count = vehicle.rotor_count
        self._inverse = (np.linalg.inv(self.allocation) if self.rotor_count == 4
                         else np.linalg.pinv(self.allocation))
        self._inverse_rows = np.ascontiguousarray(self._inverse, dtype=np.float64)
        self._cf = np.array([float(c) for c in vehicle.rotor_thrust_coefficients_n_s2])
        self._max_speed = vehicle.max_rotor_speed_rad_s
        # The thrust range all rotors share (the smallest rotor's top), so the collective
        # and the torques move within what every rotor can give.
        self._max_thrust = float(min(c * self._max_speed ** 2 for c in self._cf.tolist()))
        self.max_collective_boost_n = float(max_collective_boost_n)

    def rotor_thrusts_n(self, thrust_n: float, torque_n_m) -> list[float]:
        """Per-rotor thrusts (N) realising (u1, u2, u3, u4), before clipping."""
        out = np.empty(self.rotor_count)
        rotor_thrusts_into(float(thrust_n), float(torque_n_m[0]), float(torque_n_m[1]),
                           float(torque_n_m[2]), self._inverse_rows, out)
        return out.tolist()

    def rotor_speeds_rad_s(self, thrust_n: float, torque_n_m) -> tuple[float, ...]:
        """Rotor speeds within 0 .. omega_max for collective thrust and body torques; when
        a rotor would leave its range, the torques keep priority (``desaturate``)."""
        speeds = np.empty(self.rotor_count)
        mixer_speeds(float(thrust_n), float(torque_n_m[0]), float(torque_n_m[1]),
                     float(torque_n_m[2]), self._inverse_rows, self._cf, self._max_thrust,
                     self.max_collective_boost_n, speeds)
        return tuple(speeds.tolist())

    def desaturate(self, thrusts: list[float]) -> list[float]:
        """Per-rotor thrusts within 0 .. T_max that keep the torques where they can: the
        collective part moves (less thrust when a rotor would exceed T_max; more when one
        would go below 0, the total by at most ``max_collective_boost_n`` above the asked one),
        and the torques are scaled down together when that is not enough or when they alone
        need more than a rotor's range. Clipping each rotor on its own loses the torque
        exactly when it is needed (a hard climb, or a low thrust in the air while the
        attitude is off)."""
        out = np.array(thrusts, dtype=np.float64)
        desaturate_in_place(out, self._max_thrust, self.max_collective_boost_n)
        return out.tolist()
