"""Rotations for an ENU world and an FLU body (REP-103).

Quaternions are Hamilton, scalar first ``(w, x, y, z)``, and map body vectors to the
world: ``v_world = R(q) v_body``. ``R`` equals the Z-Y-X (yaw, pitch, roll) matrix
``Rz(psi) Ry(theta) Rx(phi)`` (docs/paper.md; the paper's eq. (1) is garbled). ROS messages
order quaternions ``(x, y, z, w)``; conversions at the message boundary live in
``fmfc_ros.messages.wire``.

The functions are compiled with numba so that the plant kernel can call them; they are
ordinary Python functions when ``NUMBA_DISABLE_JIT=1``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def rotation_entries(qw: float, qx: float, qy: float,
                     qz: float) -> tuple[float, float, float, float, float, float, float, float, float]:
    """The 3x3 body-to-world matrix of a unit quaternion, row by row, as nine floats (for
    kernels that must not allocate in their inner loop)."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


@njit(cache=True)
def rotation_matrix(qw: float, qx: float, qy: float, qz: float) -> np.ndarray:
    """3x3 body-to-world matrix of a unit quaternion."""
    r = np.empty((3, 3))
    (r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2],
     r[2, 0], r[2, 1], r[2, 2]) = rotation_entries(qw, qx, qy, qz)
    return r


@njit(cache=True)
def euler_zyx(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad of a unit quaternion; pitch in [-pi/2, pi/2]."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    s = min(1.0, max(-1.0, s))
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@njit(cache=True)
def quaternion_from_euler_zyx(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


@njit(cache=True)
def quaternion_multiply(a0: float, a1: float, a2: float, a3: float,
                        b0: float, b1: float, b2: float, b3: float) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(cache=True)
def quaternion_from_rotation_vector(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """Unit quaternion of a rotation by |r| rad about r (exact, not small-angle)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return 1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz
    s = math.sin(0.5 * angle) / angle
    return math.cos(0.5 * angle), rx * s, ry * s, rz * s


@njit(cache=True)
def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation by ``yaw`` about the world z axis."""
    return math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)


@njit(cache=True)
def yaw_of_quaternion(qw: float, qx: float, qy: float, qz: float) -> float:
    """Heading psi of a quaternion (the Z-Y-X yaw)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@njit(cache=True)
def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi) (numba's float % is Python's: the divisor's sign)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def matrix_from_euler_zyx(roll: float, pitch: float, yaw: float) -> list[list[float]]:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` as rows of Python floats (plain Python: the
    controllers that build a matrix once per step gain nothing from a numba call)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def euler_zyx_of_matrix(r) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a rotation matrix (rows), the inverse of
    ``matrix_from_euler_zyx`` for |pitch| < pi/2. The pitch comes from an atan2, not an
    asin, so that it keeps full precision near +-pi/2 (where roll and yaw still become one)."""
    return (math.atan2(r[2][1], r[2][2]),
            math.atan2(-r[2][0], math.hypot(r[2][1], r[2][2])),
            math.atan2(r[1][0], r[0][0]))
