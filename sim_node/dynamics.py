"""Rigid-body multirotor dynamics and their fixed-step RK4 integration (numba kernel).

Newton-Euler in the world frame for translation and the body frame for rotation
(paper eqs. 2-5, with the Z-Y-X rotation of docs/paper.md):

    m dv/dt   = R(q) F_b + F_ext_w - m g e_z
    J dw/dt   = M_b - w x (J w + h_rotors)
    dq/dt     = 1/2 q * (0, w)

``F_b`` and ``M_b`` come from ``sim_node.aerodynamics`` (thrust, rotor drag, drag torque,
rolling moment, airframe drag) with the air-relative velocity of each rotor hub;
``h_rotors`` is the spin angular momentum of the rotors (gyroscopic coupling). The rotor
speeds inside a step follow the exact solution of the motor lag (``sim_node.motors``),
so each RK4 stage sees the rotor speed of its own instant, and ground contact
(``sim_node.ground``) is applied between steps.

State vector (13): position_w (m), velocity_w (m/s), quaternion (w, x, y, z), body
rate (rad/s, FLU body frame).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from fmfc_ros.model.rotation import rotation_entries
from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.aerodynamics import airframe_drag_terms, rotor_wrench_terms
from sim_node.ground import touch_down, wants_lift_off
from sim_node.motors import MotorLag, rotor_speed_at

STATE_SIZE = 13
POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
QUATERNION = slice(6, 10)
BODY_RATE = slice(10, 13)


class PlantConstants(NamedTuple):
    """Everything the kernel needs, as numba-friendly fields (SI units)."""

    mass_kg: float
    inertia_kg_m2: np.ndarray           # (3,)
    rotor_position_m: np.ndarray        # (N, 3) body frame
    rotor_direction: np.ndarray         # (N,) +1 counter-clockwise
    thrust_coefficient: np.ndarray      # (N,) C_f per rotor, N s^2
    moment_constant: np.ndarray         # (N,) C_m per rotor, m
    rotor_inertia: float
    rotor_drag_coefficient: float
    rolling_moment_coefficient: float
    body_drag_coefficient: np.ndarray   # (3,)
    gravity_m_s2: float
    contact_height_m: float
    ground_enabled: bool


def plant_constants(vehicle: VehicleParams, world: World, ground_enabled: bool = True) -> PlantConstants:
    return PlantConstants(
        mass_kg=float(vehicle.mass_kg),
        inertia_kg_m2=np.array(vehicle.inertia_kg_m2, dtype=np.float64),
        rotor_position_m=vehicle.rotor_positions_m(),
        rotor_direction=np.array(vehicle.rotor_directions, dtype=np.float64),
        thrust_coefficient=np.array(vehicle.rotor_thrust_coefficients_n_s2, dtype=np.float64),
        moment_constant=np.array(vehicle.rotor_moment_constants_m, dtype=np.float64),
        rotor_inertia=float(vehicle.rotor_inertia_kg_m2),
        rotor_drag_coefficient=float(vehicle.rotor_drag_coefficient_n_s2_m),
        rolling_moment_coefficient=float(vehicle.rolling_moment_coefficient_n_s2),
        body_drag_coefficient=np.array(vehicle.body_drag_coefficient_n_s_m, dtype=np.float64),
        gravity_m_s2=float(world.gravity_m_s2),
        contact_height_m=float(world.ground_height_m + vehicle.landing_gear_height_m),
        ground_enabled=bool(ground_enabled),
    )


@njit(cache=True)
def state_derivative(x, rotor_speed, air_velocity_w, external_force_w, c, out):
    """Write dx/dt into ``out`` for rotor speeds (rad/s), air velocity and external force."""
    # Written out in floats (no array in the innermost loop), the same terms in the same order.
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(x[6], x[7], x[8], x[9])
    # Air-relative velocity of the centre of gravity, in the body frame.
    rel_w0 = x[3] - air_velocity_w[0]
    rel_w1 = x[4] - air_velocity_w[1]
    rel_w2 = x[5] - air_velocity_w[2]
    rel_b0 = r00 * rel_w0 + r10 * rel_w1 + r20 * rel_w2
    rel_b1 = r01 * rel_w0 + r11 * rel_w1 + r21 * rel_w2
    rel_b2 = r02 * rel_w0 + r12 * rel_w1 + r22 * rel_w2
    wx, wy, wz = x[10], x[11], x[12]

    f0, f1, f2, moment_0, moment_1, moment_2, spin_momentum_z = rotor_wrench_terms(
        rotor_speed, rel_b0, rel_b1, wx, wy, wz, c)
    d0, d1, d2 = airframe_drag_terms(rel_b0, rel_b1, rel_b2, c)
    f0 += d0
    f1 += d1
    f2 += d2

    inv_m = 1.0 / c.mass_kg
    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    out[3] = (r00 * f0 + r01 * f1 + r02 * f2 + external_force_w[0]) * inv_m
    out[4] = (r10 * f0 + r11 * f1 + r12 * f2 + external_force_w[1]) * inv_m
    out[5] = (r20 * f0 + r21 * f1 + r22 * f2 + external_force_w[2]) * inv_m
    out[5] -= c.gravity_m_s2

    jx, jy, jz = c.inertia_kg_m2[0], c.inertia_kg_m2[1], c.inertia_kg_m2[2]
    lx, ly, lz = jx * wx, jy * wy, jz * wz + spin_momentum_z
    out[10] = (moment_0 - (wy * lz - wz * ly)) / jx
    out[11] = (moment_1 - (wz * lx - wx * lz)) / jy
    out[12] = (moment_2 - (wx * ly - wy * lx)) / jz

    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    out[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[9] = 0.5 * (qw * wz + qx * wy - qy * wx)


@njit(cache=True)
def rk4_step(x, speed0, speed_half, speed_full, air, force, dt, c, k1, k2, k3, k4, tmp):
    """One classical RK4 step in place; ``air``/``force`` are (3 stages, 3) at t, t+dt/2, t+dt."""
    n = x.shape[0]
    state_derivative(x, speed0, air[0], force[0], c, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    state_derivative(tmp, speed_half, air[1], force[1], c, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    state_derivative(tmp, speed_half, air[1], force[1], c, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    state_derivative(tmp, speed_full, air[2], force[2], c, k4)
    for i in range(n):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    norm = np.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for i in range(6, 10):
        x[i] /= norm


@njit(cache=True)
def advance(x, rotor_speed, landed, command, air, force, dt, lag, c):
    """Integrate ``len(air)`` physics steps of ``dt`` s with a constant rotor command.

    ``x`` (13,) and ``rotor_speed`` (N,) are updated in place; ``air`` and ``force`` are
    (n_steps, 3 stages, 3) air velocity (m/s) and external force (N) in the world frame.
    Returns the new landed flag.
    """
    n_steps = air.shape[0]
    n_rotors = rotor_speed.shape[0]
    # One block for the stages and the rotor speeds (views: one allocation per call).
    work = np.empty(5 * STATE_SIZE + 2 * n_rotors)
    k1 = work[0:STATE_SIZE]
    k2 = work[STATE_SIZE:2 * STATE_SIZE]
    k3 = work[2 * STATE_SIZE:3 * STATE_SIZE]
    k4 = work[3 * STATE_SIZE:4 * STATE_SIZE]
    tmp = work[4 * STATE_SIZE:5 * STATE_SIZE]
    speed_half = work[5 * STATE_SIZE:5 * STATE_SIZE + n_rotors]
    speed_full = work[5 * STATE_SIZE + n_rotors:5 * STATE_SIZE + 2 * n_rotors]
    for step in range(n_steps):
        for i in range(n_rotors):
            speed_half[i] = rotor_speed_at(rotor_speed[i], command[i], 0, lag)
            speed_full[i] = rotor_speed_at(rotor_speed[i], command[i], 1, lag)
        if landed:
            state_derivative(x, rotor_speed, air[step, 0], force[step, 0], c, k1)
            landed = not wants_lift_off(k1)
        if not landed:
            rk4_step(x, rotor_speed, speed_half, speed_full, air[step], force[step], dt, c,
                     k1, k2, k3, k4, tmp)
            if c.ground_enabled and x[2] < c.contact_height_m and x[5] <= 0.0:
                touch_down(x, c.contact_height_m)
                landed = True
        for i in range(n_rotors):
            rotor_speed[i] = speed_full[i]
    return landed


@njit(cache=True)
def advance_plain(x, rotor_speed, landed, command, air, force, dt, lag, c):
    """``advance`` with ``lag`` and ``c`` as plain tuples (``tuple(MotorLag)``,
    ``tuple(PlantConstants)``): numba types a plain tuple of floats and arrays in C, but a
    NamedTuple through Python, which cost more per call than ten RK4 steps."""
    return advance(x, rotor_speed, landed, command, air, force, dt,
                   MotorLag(lag[0], lag[1], lag[2], lag[3]),
                   PlantConstants(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9],
                                  c[10], c[11], c[12]))


__all__ = ['STATE_SIZE', 'POSITION', 'VELOCITY', 'QUATERNION', 'BODY_RATE', 'PlantConstants',
           'plant_constants', 'state_derivative', 'rk4_step', 'advance', 'advance_plain',
           'MotorLag']
