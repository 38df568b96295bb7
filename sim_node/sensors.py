"""RotorS's odometry sensor (gazebo_odometry_plugin): ground truth plus noise.

Per axis, each measurement adds zero-mean Gaussian noise and uniform noise in
[-u, u] (RotorS's ``noise_normal_*`` and ``noise_uniform_*``) to the position (world),
the orientation (a small rotation applied in the body frame, as RotorS does), and the
linear and angular velocity (body frame). The draws come from one seeded generator in a
fixed order, so a run is reproducible. With noise disabled the sensor returns the ground
truth and draws nothing.
"""
from __future__ import annotations

import math

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from numba import njit

from fmfc_ros.model.rotation import quaternion_from_rotation_vector, quaternion_multiply
from fmfc_ros.model.samples import OdometrySample
from fmfc_ros.params.spec import Spec, read_params


def _triple(name: str, description: str, unit: str) -> Spec:
    return Spec(name, 'float[]', description, unit, low=0.0, high=1.0e3, length=3)


NOISE_SPECS = (
    Spec('enabled', 'bool', 'add noise to odometry_sensor1 (ground truth never has noise)'),
    Spec('seed', 'int', 'seed of the noise generator', '', low=0, high=2**31 - 1),
    _triple('position_stddev_m', 'Gaussian noise on position (world x, y, z)', 'm'),
    _triple('orientation_stddev_rad', 'Gaussian noise on orientation (body x, y, z)', 'rad'),
    _triple('linear_velocity_stddev_m_s', 'Gaussian noise on linear velocity (body)', 'm/s'),
    _triple('angular_velocity_stddev_rad_s', 'Gaussian noise on angular velocity (body)', 'rad/s'),
    _triple('position_uniform_m', 'half-width of uniform noise on position', 'm'),
    _triple('orientation_uniform_rad', 'half-width of uniform noise on orientation', 'rad'),
    _triple('linear_velocity_uniform_m_s', 'half-width of uniform noise on linear velocity', 'm/s'),
    _triple('angular_velocity_uniform_rad_s', 'half-width of uniform noise on angular velocity',
            'rad/s'),
)


@dataclass(frozen=True)
class OdometryNoise:
    enabled: bool
    seed: int
    position_stddev_m: tuple[float, float, float]
    orientation_stddev_rad: tuple[float, float, float]
    linear_velocity_stddev_m_s: tuple[float, float, float]
    angular_velocity_stddev_rad_s: tuple[float, float, float]
    position_uniform_m: tuple[float, float, float]
    orientation_uniform_rad: tuple[float, float, float]
    linear_velocity_uniform_m_s: tuple[float, float, float]
    angular_velocity_uniform_rad_s: tuple[float, float, float]

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str,
                    prefix: str = 'odometry_noise.') -> 'OdometryNoise':
        return cls(**read_params(NOISE_SPECS, params, where, prefix))


@njit(cache=True)
def add_noise(odom, rng, sigma, half_width):
    """One reading's noise into ``odom`` (position 3, orientation wxyz 4, linear and angular
    velocity 3 each), in place: Gaussian plus uniform draws in a fixed order, the orientation
    turned by a small rotation in the body frame and normalised. The sensor and the
    compiled loop (``fmfc_ros.engine.compiled``) both call this."""
    noise = rng.standard_normal((4, 3)) * sigma + rng.uniform(-1.0, 1.0, (4, 3)) * half_width
    for k in range(3):
        odom[k] = odom[k] + noise[0, k]
    dq = quaternion_from_rotation_vector(noise[1, 0], noise[1, 1], noise[1, 2])
    q = quaternion_multiply(odom[3], odom[4], odom[5], odom[6], dq[0], dq[1], dq[2], dq[3])
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for k in range(4):
        odom[3 + k] = q[k] / norm
    for k in range(3):
        odom[7 + k] = odom[7 + k] + noise[2, k]
        odom[10 + k] = odom[10 + k] + noise[3, k]


class OdometrySensor:
    """Turns the true state into an odometry measurement."""

    def __init__(self, noise: OdometryNoise | None = None) -> None:
        self._noise = noise if (noise is not None and noise.enabled) else None
        self._rng = np.random.default_rng(noise.seed if noise is not None else 0)
        if self._noise is not None:
            n = self._noise
            self._sigma = np.array([n.position_stddev_m, n.orientation_stddev_rad,
                                    n.linear_velocity_stddev_m_s, n.angular_velocity_stddev_rad_s])
            self._half_width = np.array([n.position_uniform_m, n.orientation_uniform_rad,
                                         n.linear_velocity_uniform_m_s,
                                         n.angular_velocity_uniform_rad_s])

    def measure(self, truth: OdometrySample) -> OdometrySample:
        if self._noise is None:
            return truth
        odom = np.array((*truth.position_m, *truth.orientation_wxyz,
                         *truth.linear_velocity_body_m_s, *truth.angular_velocity_body_rad_s),
                        dtype=np.float64)
        add_noise(odom, self._rng, self._sigma, self._half_width)
        v = odom.tolist()
        return OdometrySample(truth.stamp_ns, (v[0], v[1], v[2]), (v[3], v[4], v[5], v[6]),
                              (v[7], v[8], v[9]), (v[10], v[11], v[12]))
