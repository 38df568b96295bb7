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
def rotor_wrench_terms(rotor_speed, air_x_b, air_y_b, wx, wy, wz, c):
    """Body-frame force (N) and moment (N m) of the rotors and their spin momentum (N m s)
    as seven floats (fx, fy, fz, mx, my, mz, spin), for air velocity (air_x_b, air_y_b, .)
    in the body frame: the plant's inner loop calls this without allocating."""
    f0 = f1 = f2 = 0.0
    m0 = m1 = m2 = 0.0
    spin_momentum = 0.0
    for i in range(c.rotor_position_m.shape[0]):
        speed = rotor_speed[i]
        abs_speed = abs(speed)
        thrust = c.thrust_coefficient[i] * speed * abs_speed
        rx = c.rotor_position_m[i, 0]
        ry = c.rotor_position_m[i, 1]
        rz = c.rotor_position_m[i, 2]
        ux = air_x_b + wy * rz - wz * ry
        uy = air_y_b + wz * rx - wx * rz
        fx = -abs_speed * c.rotor_drag_coefficient * ux
        fy = -abs_speed * c.rotor_drag_coefficient * uy
        f0 += fx
        f1 += fy
        f2 += thrust
        m0 += ry * thrust - rz * fy - abs_speed * c.rolling_moment_coefficient * ux
        m1 += rz * fx - rx * thrust - abs_speed * c.rolling_moment_coefficient * uy
        m2 += rx * fy - ry * fx - c.rotor_direction[i] * c.moment_constant[i] * thrust
        spin_momentum += c.rotor_direction[i] * speed
    return f0, f1, f2, m0, m1, m2, spin_momentum * c.rotor_inertia


@njit(cache=True)
def rotor_wrench(rotor_speed, air_velocity_b, wx, wy, wz, c):
    """Body-frame force (N), moment (N m) of the rotors and their spin momentum (N m s)."""
    f0, f1, f2, m0, m1, m2, spin = rotor_wrench_terms(rotor_speed, air_velocity_b[0],
                                                      air_velocity_b[1], wx, wy, wz, c)
    force = np.empty(3)
    moment = np.empty(3)
    force[0], force[1], force[2] = f0, f1, f2
    moment[0], moment[1], moment[2] = m0, m1, m2
    return force, moment, spin


@njit(cache=True)
def airframe_drag_terms(air_x_b, air_y_b, air_z_b, c):
    """Linear airframe drag in the body frame (N), as three floats."""
    return (-c.body_drag_coefficient[0] * air_x_b, -c.body_drag_coefficient[1] * air_y_b,
            -c.body_drag_coefficient[2] * air_z_b)


@njit(cache=True)
def airframe_drag_force(air_velocity_b, c):
    """Linear airframe drag in the body frame (N)."""
    out = np.empty(3)
    out[0], out[1], out[2] = airframe_drag_terms(air_velocity_b[0], air_velocity_b[1],
                                                 air_velocity_b[2], c)
    return out
