"""Control allocation of the "+" quadrotor (paper eq. 11): u1..u4 to rotor speeds.

With rotor thrusts T_i = C_f omega_i^2 at hub positions (x_i, y_i) and spin directions
s_i (+1 counter-clockwise), the plant produces

    u1 = sum T_i,   u2 = sum y_i T_i,   u3 = -sum x_i T_i,   u4 = -sum s_i C_m T_i

i.e. u2 = l (T_left - T_right), u3 = l (T_back - T_front) and, with RotorS's directions,
u4 = C_m (T_front + T_back - T_left - T_right). The mixer inverts this matrix with the
controller's own (nominal) C_f, C_m and arm length, clips each thrust to what a rotor
can give (0 .. C_f omega_max^2) and returns omega_i = sqrt(T_i / C_f).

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
        positions = vehicle.rotor_positions_m()
        directions = np.asarray(vehicle.rotor_directions, dtype=np.float64)
        self.allocation = np.vstack([
            np.ones(4),
            positions[:, 1],
            -positions[:, 0],
            -directions * vehicle.moment_constant_m,
        ])
        self._inverse = np.linalg.inv(self.allocation)
        self._inverse_rows = [tuple(float(x) for x in row) for row in self._inverse]
        self._cf = vehicle.thrust_coefficient_n_s2
        self._max_speed = vehicle.max_rotor_speed_rad_s
        self._max_thrust = self._cf * self._max_speed ** 2
        self.max_collective_boost_n = max_collective_boost_n

    def rotor_thrusts_n(self, thrust_n: float, torque_n_m) -> list[float]:
        """Per-rotor thrusts (N) realising (u1, u2, u3, u4) exactly, before clipping."""
        u0, u1, u2, u3 = thrust_n, torque_n_m[0], torque_n_m[1], torque_n_m[2]
        return [r[0] * u0 + r[1] * u1 + r[2] * u2 + r[3] * u3 for r in self._inverse_rows]

    def rotor_speeds_rad_s(self, thrust_n: float, torque_n_m) -> tuple[float, float, float, float]:
        """Rotor speeds within 0 .. omega_max for collective thrust and body torques; when
        a rotor would leave its range, the torques keep priority (``desaturate``)."""
        thrusts = self.rotor_thrusts_n(thrust_n, torque_n_m)
        top = self._max_thrust
        if not (0.0 <= thrusts[0] <= top and 0.0 <= thrusts[1] <= top
                and 0.0 <= thrusts[2] <= top and 0.0 <= thrusts[3] <= top):
            thrusts = self.desaturate(thrusts)
        cf = self._cf
        # Written out (this runs at every control step): the same operations per rotor.
        t0, t1, t2, t3 = thrusts
        return (math.sqrt(min(max(t0, 0.0), top) / cf), math.sqrt(min(max(t1, 0.0), top) / cf),
                math.sqrt(min(max(t2, 0.0), top) / cf), math.sqrt(min(max(t3, 0.0), top) / cf))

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
