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
from fmfc_ros.control.fuzzy import UNIT_SCALING, FuzzyGainScheduler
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
    plant = sim_config.build_plant()   # the NamedTuple entry point, for other callers
    zeros = np.zeros((1, 3, 3))
    dynamics.advance(plant._x.copy(), plant._rotor_speed.copy(), plant.landed,
                     np.zeros(plant.vehicle.rotor_count),
                     zeros, zeros, plant._dt_s, plant._lag, plant._constants)
    _warm = True
