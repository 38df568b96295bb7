"""Compile, or load from numba's on-disk cache, every jitted function of the package.

numba compiles a function at its first call, and even a cached one costs a load then. In
a run that first call comes mid-flight (the fuzzy scheduler's first gains at take-off), so
the engine calls ``warm_up`` before it starts its clock: ``RunResult.wall_s`` is the
flying alone. ``make install`` runs ``python -m fmfc_ros.engine.precompile`` once, so that
the cache sits next to the installed package and the first run after set-up is no slower
than the next.
"""
from __future__ import annotations

import numpy as np

from fmfc_ros.model import rotation
from fmfc_ros.control.attitude import pid_law
from fmfc_ros.control.estimators import lowpass_update, raw_estimate, window_update
from fmfc_ros.control.fuzzy import UNIT_SCALING, FuzzyGainScheduler
from fmfc_ros.control.fuzzy_pid import (axis_acceleration, bumpless_integral, collective_thrust,
                                        integral_step)
from fmfc_ros.control.mav_attitude import mav_pid_law
from fmfc_ros.control.model_free import model_free_input
from fmfc_ros.control.position import tilt_command, yaw_rate_command
from fmfc_ros.model.metrics import add_sample
from fmfc_ros.model.scalar import clip
from sim_node.safety import tilt_rad
from sim_node import dynamics
from sim_node.config import SimConfig

_warm = False


def warm_up(sim_config: SimConfig) -> None:
    """Call each jitted function once (once per process; later calls return at once)."""
    global _warm
    if _warm:
        return
    sim_config.warm_up()   # the plant's kernel and the noisy sensor's rotations
    FuzzyGainScheduler(UNIT_SCALING).gains(0.3, -0.2)
    rotation.rotation_matrix(1.0, 0.0, 0.0, 0.0)
    rotation.euler_zyx(1.0, 0.0, 0.0, 0.0)
    rotation.quaternion_from_euler_zyx(0.0, 0.0, 0.0)
    rotation.quaternion_multiply(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    rotation.quaternion_from_rotation_vector(0.0, 0.0, 0.0)
    rotation.yaw_quaternion(0.0)
    rotation.yaw_of_quaternion(1.0, 0.0, 0.0, 0.0)
    rotation.wrap_angle(0.5)
    add_sample(np.zeros(7), 0.0, 0.0, 1.0, 0.0, 0.0, 1.1, 7.0)
    tilt_rad(1.0, 0.0, 0.0, 0.0)
    # The outer loops' laws (what the position controllers call).
    clip(0.5, 0.0, 1.0)
    tilt_command(0.1, 0.2, 0.3, 9.81, 0.5)
    yaw_rate_command(1.8, 0.1, 0.0, 0.0, 1.5)
    model_free_input(0.1, 0.0, 0.1, 0.1, 1.0, 1.0, 1.0)
    raw_estimate(0.1, 0.0, 0.01, 1.0, 0.1)
    lowpass_update(np.zeros(1), 0.1, 0.01, 0.1)
    window_update(np.ones(3) / 3.0, np.zeros(3), 2, 0.1)
    integral_step(0.0, 0.1, 0.01, False, 0.1, 0.1, 1.0)
    axis_acceleration(0.0, 0.1, 0.1, 0.0, 1.0, 1.0, 1.0)
    collective_thrust(0.7, 9.81, 0.1, 0.0, 0.0)
    bumpless_integral(0.1, 2, 9.81, 0.7, 1.0, 1.0)
    # The inner loops' laws (what AttitudeController and MavPidAttitudeController call).
    rows, speeds = np.eye(4), np.zeros(4)
    pid_law(np.ones((4, 3)), np.zeros(3), 0.01, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01,
            0.01, 7.0, rows, np.ones(4), 10.0, 1.0, speeds)
    mav_pid_law(np.ones(8), rows, np.ones(3), 800.0, np.zeros(2), 1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0.01, 0.01, 0.01, 7.0, speeds)
    plant = sim_config.build_plant()   # the NamedTuple entry point, for other callers
    zeros = np.zeros((1, 3, 3))
    dynamics.advance(plant._x.copy(), plant._rotor_speed.copy(), plant.landed,
                     np.zeros(plant.vehicle.rotor_count),
                     zeros, zeros, plant._dt_s, plant._lag, plant._constants)
    _warm = True
