"""Wall time of rotorpy's sequential simulator on the paper's 50 s square trajectory.

What it measures: time.perf_counter() around one rotorpy ``Environment.run`` of 50 s
of simulated flight (AscTec Hummingbird parameters shipped by rotorpy, rotorpy's
SE3Control, NoWind, rotorpy's default ``sim_rate`` of 100 Hz: one controller update
and one scipy ``solve_ivp`` RK45 (adaptive) integration of the plant per 10 ms step,
plus rotorpy's default IMU/mocap/null-estimator bookkeeping every step). Prints one
JSON line with the wall time, the real-time factor (sim_s / wall_s) and the largest
position tracking error |x - x_des| over the run.

Standalone: it uses only rotorpy and numpy, nothing from fmfc_ros, and is meant for a
separate venv so that rotorpy never enters the project's own:

    python3 -m venv /tmp/rotorpy-venv && /tmp/rotorpy-venv/bin/pip install rotorpy
    /tmp/rotorpy-venv/bin/python benchmarks/rotorpy_square.py

Trajectory (2 m x 2 m square at 2 m altitude), with s5(s) = s^5 / (s^5 + (5 - s)^5)
on 0 <= s <= 5, 0 before and 1 after:
    z = 2 s5(t-5) - 2 s5(t-40),  x = 2 s5(t-10) - 2 s5(t-25),
    y = 2 s5(t-15) - 2 s5(t-30),  yaw = 0.
Position, velocity and acceleration are analytic; jerk and snap are returned as zeros
(rotorpy's SE3Control reads only x, x_dot, x_ddot, yaw and yaw_dot, so this changes
nothing here).
"""
import json
import time
from importlib.metadata import version

import numpy as np
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.environments import Environment
from rotorpy.vehicles.hummingbird_params import quad_params
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.wind.default_winds import NoWind

SIM_S = 50.0


def s5(s):
    """s5 and its first two derivatives with respect to s."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 5.0:
        return 1.0, 0.0, 0.0
    u, w = s ** 5, (5.0 - s) ** 5
    d = u + w
    d1 = 5.0 * s ** 4 - 5.0 * (5.0 - s) ** 4
    n = 25.0 * s ** 4 * (5.0 - s) ** 4                           # f' = n / d^2
    n1 = 100.0 * s ** 3 * (5.0 - s) ** 3 * (5.0 - 2.0 * s)
    return u / d, n / d ** 2, (n1 * d - 2.0 * n * d1) / d ** 3


class SquareTraj:
    """The paper's square as a rotorpy trajectory (update(t) -> flat outputs)."""

    # (start time of the rise, start time of the fall) for x, y, z; amplitude 2 m.
    EDGES = ((10.0, 25.0), (15.0, 30.0), (5.0, 40.0))

    def update(self, t):
        pva = np.zeros((3, 3))                                    # rows: x, x_dot, x_ddot
        for axis, (up, down) in enumerate(self.EDGES):
            pva[:, axis] = 2.0 * (np.array(s5(t - up)) - np.array(s5(t - down)))
        zero = np.zeros(3)
        return {'x': pva[0], 'x_dot': pva[1], 'x_ddot': pva[2],
                'x_dddot': zero, 'x_ddddot': zero.copy(),
                'yaw': 0.0, 'yaw_dot': 0.0, 'yaw_ddot': 0.0}


def main():
    # Start at rest at the origin (the trajectory's t = 0 point) with rotors at hover
    # speed; rotorpy's default initial rotor speed (1788.53 rad/s) is above the
    # Hummingbird's 1500 rad/s limit.
    hover = np.sqrt(quad_params['mass'] * 9.81 / (4 * quad_params['k_eta']))
    initial_state = {'x': np.zeros(3), 'v': np.zeros(3), 'q': np.array([0.0, 0.0, 0.0, 1.0]),
                     'w': np.zeros(3), 'wind': np.zeros(3), 'rotor_speeds': np.full(4, hover)}
    env = Environment(vehicle=Multirotor(quad_params, initial_state=initial_state),
                      controller=SE3Control(quad_params), trajectory=SquareTraj(),
                      wind_profile=NoWind())                      # sim_rate left at its default
    start = time.perf_counter()
    result = env.run(t_final=SIM_S, use_mocap=False, terminate=False, plot=False,
                     animate_bool=False, verbose=False)
    wall_s = time.perf_counter() - start
    error = np.linalg.norm(result['state']['x'] - result['flat']['x'], axis=1)
    print(json.dumps({'simulator': 'rotorpy', 'version': version('rotorpy'), 'sim_s': SIM_S,
                      'wall_s': round(wall_s, 4), 'real_time_factor': round(SIM_S / wall_s, 2),
                      'sim_rate_hz': env.sim_rate, 'vehicle': 'hummingbird',
                      'max_position_error_m': round(float(error.max()), 5),
                      'exit': result['exit'].value, 'steps': len(result['time']) - 1}))


if __name__ == '__main__':
    main()
