"""Rotor and airframe aerodynamics as RotorS models them (gazebo_motor_model.cpp).

Per rotor i (any number of them) with speed omega_i >= 0, spin direction s_i (+1
counter-clockwise), its own C_f and C_m, and hub
position r_i in the body frame (FLU), and u_i = v_air_b + w x r_i the air-relative
velocity of the hub with v_perp,i its part perpendicular to the rotor axis (body z):

    thrust            T_i = C_f omega_i^2                     along +z_b
    rotor drag        F_i = -|omega_i| c_drag v_perp,i        (Martin & Salaun 2010)
    drag torque       Q_i = -s_i C_m T_i                      about z_b
    rolling moment    R_i = -|omega_i| c_roll v_perp,i
    moment of forces  r_i x (F_i + T_i e_z)

so that for the "+" quadrotor (rotors front, left, back, right) M_x = l (T_1 - T_3) and
M_y = l (T_2 - T_0) (the paper's M_phi = l (T2 - T4), M_theta = l (T3 - T1)). The airframe adds a linear drag
-c_body * v_air_b per body axis (this project's choice; RotorS has none).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rotor_wrench(rotor_speed, air_velocity_b, wx, wy, wz, c):
    """Body-frame force (N), moment (N m) of the rotors and their spin momentum (N m s)."""
    force = np.zeros(3)
    moment = np.zeros(3)
    spin_momentum = 0.0
    for i in range(c.rotor_position_m.shape[0]):
        speed = rotor_speed[i]
        abs_speed = abs(speed)
        thrust = c.thrust_coefficient[i] * speed * abs_speed
        rx = c.rotor_position_m[i, 0]
        ry = c.rotor_position_m[i, 1]
        rz = c.rotor_position_m[i, 2]
        ux = air_velocity_b[0] + wy * rz - wz * ry
        uy = air_velocity_b[1] + wz * rx - wx * rz
        fx = -abs_speed * c.rotor_drag_coefficient * ux
        fy = -abs_speed * c.rotor_drag_coefficient * uy
        force[0] += fx
        force[1] += fy
        force[2] += thrust
        moment[0] += ry * thrust - rz * fy - abs_speed * c.rolling_moment_coefficient * ux
        moment[1] += rz * fx - rx * thrust - abs_speed * c.rolling_moment_coefficient * uy
        moment[2] += rx * fy - ry * fx - c.rotor_direction[i] * c.moment_constant[i] * thrust
        spin_momentum += c.rotor_direction[i] * speed
    return force, moment, spin_momentum * c.rotor_inertia


@njit(cache=True)
def airframe_drag_force(air_velocity_b, c):
    """Linear airframe drag in the body frame (N)."""
    out = np.empty(3)
    for k in range(3):
        out[k] = -c.body_drag_coefficient[k] * air_velocity_b[k]
    return out
