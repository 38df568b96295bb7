"""The RotorS-like odometry sensor: exact when noise is off, seeded and calibrated when on."""
import numpy as np
import pytest

from fmfc_ros.model.samples import OdometrySample
from sim_node.sensors import OdometryNoise, OdometrySensor

TRUTH = OdometrySample(10, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), (0.5, 0.0, -0.1), (0.0, 0.1, 0.0))


def noise(enabled=True, seed=3, **levels):
    zero = (0.0, 0.0, 0.0)
    fields = dict(position_stddev_m=zero, orientation_stddev_rad=zero,
                  linear_velocity_stddev_m_s=zero, angular_velocity_stddev_rad_s=zero,
                  position_uniform_m=zero, orientation_uniform_rad=zero,
                  linear_velocity_uniform_m_s=zero, angular_velocity_uniform_rad_s=zero)
    fields.update(levels)
    return OdometryNoise(enabled=enabled, seed=seed, **fields)


def test_disabled_noise_returns_ground_truth_exactly():
    sensor = OdometrySensor(noise(enabled=False, position_stddev_m=(1.0, 1.0, 1.0)))
    assert sensor.measure(TRUTH) is TRUTH


def test_noise_is_reproducible_for_a_seed_and_differs_between_seeds():
    levels = dict(position_stddev_m=(0.01, 0.01, 0.01), orientation_stddev_rad=(0.017,) * 3)
    a = [OdometrySensor(noise(seed=1, **levels)).measure(TRUTH) for _ in range(2)]
    b = OdometrySensor(noise(seed=2, **levels)).measure(TRUTH)
    assert a[0] == a[1]
    assert a[0] != b


def test_noise_has_the_configured_spread_and_keeps_the_quaternion_unit():
    sensor = OdometrySensor(noise(position_stddev_m=(0.01, 0.02, 0.03),
                                  linear_velocity_uniform_m_s=(0.1, 0.1, 0.1),
                                  orientation_stddev_rad=(0.017, 0.017, 0.017)))
    samples = [sensor.measure(TRUTH) for _ in range(20000)]
    pos = np.array([s.position_m for s in samples]) - TRUTH.position_m
    vel = np.array([s.linear_velocity_body_m_s for s in samples]) - TRUTH.linear_velocity_body_m_s
    np.testing.assert_allclose(pos.std(axis=0), [0.01, 0.02, 0.03], rtol=0.03)
    np.testing.assert_allclose(np.abs(pos.mean(axis=0)), 0.0, atol=1e-3)
    np.testing.assert_allclose(vel.std(axis=0), 0.1 / np.sqrt(3), rtol=0.03)
    assert np.abs(vel).max() <= 0.1
    norms = np.linalg.norm([s.orientation_wxyz for s in samples], axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-15)
    # Small-angle orientation noise: x component of the quaternion ~ half the angle.
    qx = np.array([s.orientation_wxyz[1] for s in samples])
    assert qx.std() == pytest.approx(0.017 / 2, rel=0.03)


def test_packaged_noise_levels_are_rotors_and_off_by_default():
    from fmfc_ros.params.files import config_path, params_for_node
    params = params_for_node([config_path('sim.yaml')], '/hummingbird/sim_node')
    n = OdometryNoise.from_params(params, 'sim.yaml')
    assert not n.enabled
    assert n.position_stddev_m == (0.01, 0.01, 0.01)
    assert n.orientation_stddev_rad == (0.017, 0.017, 0.017)
    assert n.linear_velocity_stddev_m_s == (0.01, 0.01, 0.01)
