"""RotorS's odometry sensor (gazebo_odometry_plugin): ground truth plus noise.

Per axis, each measurement adds zero-mean Gaussian noise and uniform noise in
[-u, u] (RotorS's ``noise_normal_*`` and ``noise_uniform_*``) to the position (world),
the orientation (a small rotation applied in the body frame, as RotorS does), and the
linear and angular velocity (body frame). The draws come from one seeded generator in a
fixed order, so a run is reproducible. With noise disabled the sensor returns the ground
truth and draws nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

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
        noise = (self._rng.standard_normal((4, 3)) * self._sigma
                 + self._rng.uniform(-1.0, 1.0, (4, 3)) * self._half_width)
        position = tuple(float(p + d) for p, d in zip(truth.position_m, noise[0]))
        dq = quaternion_from_rotation_vector(noise[1, 0], noise[1, 1], noise[1, 2])
        q = quaternion_multiply(*truth.orientation_wxyz, *dq)
        norm = float(np.sqrt(sum(c * c for c in q)))
        orientation = tuple(float(c / norm) for c in q)
        linear = tuple(float(v + d) for v, d in zip(truth.linear_velocity_body_m_s, noise[2]))
        angular = tuple(float(w + d) for w, d in zip(truth.angular_velocity_body_rad_s, noise[3]))
        return OdometrySample(truth.stamp_ns, position, orientation, linear, angular)
