"""Flat-ground contact: the vehicle rests on its landing gear until it can climb.

A resting vehicle is held exactly (no sinking, bouncing or sliding: the gear's friction
takes any horizontal force) until the forces on it would accelerate it upwards. A
descending vehicle that reaches the contact height stops there, level, keeping its
heading; the model has no bounce and no tipping over.
"""
from __future__ import annotations

from numba import njit

from fmfc_ros.model.rotation import yaw_of_quaternion, yaw_quaternion


@njit(cache=True)
def wants_lift_off(derivative) -> bool:
    """True when the free-body vertical acceleration is upwards."""
    return derivative[5] > 0.0


@njit(cache=True)
def touch_down(x, contact_height_m: float) -> None:
    """Put state ``x`` at rest on the ground, level, with its heading kept."""
    yaw = yaw_of_quaternion(x[6], x[7], x[8], x[9])
    qw, qx, qy, qz = yaw_quaternion(yaw)
    x[2] = contact_height_m
    for k in (3, 4, 5, 10, 11, 12):
        x[k] = 0.0
    x[6], x[7], x[8], x[9] = qw, qx, qy, qz
