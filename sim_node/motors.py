"""RotorS motor model: a first-order lag on rotor speed, faster up than down.

RotorS filters the commanded speed with ``tau_up`` when the command exceeds the current
speed and ``tau_down`` otherwise; with the command held over a step this is the exact
solution ``omega(t0 + s) = c + (omega(t0) - c) exp(-s / tau)``. The plant evaluates it at
each RK4 stage, so the lag is integrated exactly, not approximated.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from fmfc_ros.model.vehicle import VehicleParams


class MotorLag(NamedTuple):
    """exp(-s / tau) at s = dt/2 and s = dt, for spinning up and down."""

    up_half: float
    up_full: float
    down_half: float
    down_full: float


def motor_lag(vehicle: VehicleParams, dt_s: float) -> MotorLag:
    up, down = vehicle.motor_time_constant_up_s, vehicle.motor_time_constant_down_s
    return MotorLag(math.exp(-0.5 * dt_s / up), math.exp(-dt_s / up),
                    math.exp(-0.5 * dt_s / down), math.exp(-dt_s / down))


@njit(cache=True)
def rotor_speed_at(speed0: float, command: float, full_step: int, lag: MotorLag) -> float:
    """Rotor speed (rad/s) half a step (``full_step=0``) or a full step after ``speed0``."""
    if command > speed0:
        alpha = lag.up_full if full_step else lag.up_half
    else:
        alpha = lag.down_full if full_step else lag.down_half
    return command + (speed0 - command) * alpha
