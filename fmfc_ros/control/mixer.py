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

from fmfc_ros.model.vehicle import VehicleParams


class Mixer:
    def __init__(self, vehicle: VehicleParams, max_collective_boost_n: float = math.inf) -> None:
        self.allocation = vehicle.allocation_matrix()
        self.rotor_count = vehicle.rotor_count
        self._inverse = (np.linalg.inv(self.allocation) if self.rotor_count == 4
                         else np.linalg.pinv(self.allocation))
        self._inverse_rows = [tuple(float(x) for x in row) for row in self._inverse]
        self._cf = tuple(float(c) for c in vehicle.rotor_thrust_coefficients_n_s2)
        self._max_speed = vehicle.max_rotor_speed_rad_s
        # The thrust range all rotors share (the smallest rotor's top), so the collective
        # and the torques move within what every rotor can give.
        self._max_thrust = min(c * self._max_speed ** 2 for c in self._cf)
        self.max_collective_boost_n = max_collective_boost_n

    def rotor_thrusts_n(self, thrust_n: float, torque_n_m) -> list[float]:
        """Per-rotor thrusts (N) realising (u1, u2, u3, u4), before clipping."""
        u0, u1, u2, u3 = thrust_n, torque_n_m[0], torque_n_m[1], torque_n_m[2]
        return [r[0] * u0 + r[1] * u1 + r[2] * u2 + r[3] * u3 for r in self._inverse_rows]

    def rotor_speeds_rad_s(self, thrust_n: float, torque_n_m) -> tuple[float, ...]:
        """Rotor speeds within 0 .. omega_max for collective thrust and body torques; when
        a rotor would leave its range, the torques keep priority (``desaturate``)."""
        thrusts = self.rotor_thrusts_n(thrust_n, torque_n_m)
        top = self._max_thrust
        for t in thrusts:
            if not 0.0 <= t <= top:
                thrusts = self.desaturate(thrusts)
                break
        return tuple(math.sqrt(min(max(t, 0.0), top) / cf) for t, cf in zip(thrusts, self._cf))

    def desaturate(self, thrusts: list[float]) -> list[float]:
        """Per-rotor thrusts within 0 .. T_max that keep the torques where they can: the
        collective part moves (less thrust when a rotor would exceed T_max; more when one
        would go below 0, the total by at most ``max_collective_boost_n`` above the asked one),
        and the torques are scaled down together when that is not enough or when they alone
        need more than a rotor's range. Clipping each rotor on its own loses the torque
        exactly when it is needed (a hard climb, or a low thrust in the air while the
        attitude is off)."""
        mean = sum(thrusts) / len(thrusts)
        differential = [t - mean for t in thrusts]
        low, high = min(differential), max(differential)
        span = high - low
        if span > self._max_thrust:
            scale = self._max_thrust / span
            differential = [d * scale for d in differential]
            low, high = low * scale, high * scale
        ceiling = max(mean, 0.0) + self.max_collective_boost_n / len(thrusts)
        collective = min(max(mean, min(-low, ceiling)), self._max_thrust - high)
        if collective + low < 0.0:   # the boost is not enough: the torques give way together
            scale = max(collective, 0.0) / -low
            differential = [d * scale for d in differential]
        return [collective + d for d in differential]
