"""Trajectories against the formulas of docs/paper.md, metrics against hand computations, the mixer
against its allocation, and the reference queue's RotorS semantics."""
import math

import numpy as np
import pytest

from fmfc_ros.control.mixer import Mixer
from fmfc_ros.model.metrics import TrackingMetrics, compute_metrics
from fmfc_ros.model.reference_queue import ReferenceQueue
from fmfc_ros.model.rotation import yaw_of_quaternion
from fmfc_ros.model.samples import nanoseconds
from fmfc_ros.model.trajectories import load_trajectory, smooth_step
from fmfc_ros.model.vehicle import load_vehicle


def s5(s):
    """docs/paper.md: s^5 / (s^5 + (5 - s)^5) on [0, 5], 0 before, 1 after."""
    if s < 0:
        return 0.0
    if s > 5:
        return 1.0
    return s ** 5 / (s ** 5 + (5 - s) ** 5)


def test_square_is_the_formula_of_docs_paper():
    square = load_trajectory('square')
    assert square.duration_s == 50.0
    for t in np.linspace(0.0, 50.0, 1001):
        ref = square.sample(nanoseconds(t))
        expected = (2 * s5(t - 10) - 2 * s5(t - 25), 2 * s5(t - 15) - 2 * s5(t - 30),
                    2 * s5(t - 5) - 2 * s5(t - 40))
        np.testing.assert_allclose(ref.position_m, expected, atol=1e-12, err_msg=f't = {t}')
        assert yaw_of_quaternion(*ref.orientation_wxyz) == 0.0


@pytest.mark.parametrize('t', [0.0, 5.0, 14.9, 15.0, 15.1, 19.9, 20.0, 20.1, 33.0, 45.13])
def test_aggressive_is_the_papers_climb_and_figure_eight(t):
    ref = load_trajectory('aggressive').sample(nanoseconds(t))
    if t < 15:
        expected = (0.0, 0.0, 5 * math.sin(2 * math.pi * t / 60))
    elif t < 20:
        expected = (0.0, 0.0, 5.0)
    else:
        expected = (1 - math.cos(0.25 * (t - 20)), math.sin(0.5 * (t - 20)), 5.0)
    np.testing.assert_allclose(ref.position_m, expected, atol=1e-12)
    assert load_trajectory('aggressive').duration_s == pytest.approx(20 + 8 * math.pi)


@pytest.mark.parametrize('name', ['square', 'aggressive', 'circle', 'helix', 'hover'])
def test_velocity_and_acceleration_are_the_derivatives_of_position(name):
    traj = load_trajectory(name)
    h = 1e-4
    for t in np.linspace(0.3, traj.duration_s - 0.3, 97):
        if name == 'aggressive' and abs(t - 20.0) < 2 * h:
            continue
        p = [np.array(traj.sample(nanoseconds(t + d)).position_m) for d in (-h, 0.0, h)]
        v = [np.array(traj.sample(nanoseconds(t + d)).velocity_m_s) for d in (-h, h)]
        ref = traj.sample(nanoseconds(t))
        np.testing.assert_allclose(ref.velocity_m_s, (p[2] - p[0]) / (2 * h), atol=2e-5)
        np.testing.assert_allclose(ref.acceleration_m_s2, (v[1] - v[0]) / (2 * h), atol=2e-4)


def test_smooth_step_is_continuous_with_flat_ends():
    assert smooth_step(0.0, 5.0) == (0.0, 0.0, 0.0)
    assert smooth_step(5.0, 5.0) == (1.0, 0.0, 0.0)
    value, rate, accel = smooth_step(2.5, 5.0)
    assert value == pytest.approx(0.5) and rate == pytest.approx(1.0) and abs(accel) < 1e-12
    assert smooth_step(1e-3, 5.0)[1] < 1e-9 and smooth_step(5 - 1e-3, 5.0)[1] < 1e-9


def test_ise_and_isci_integrate_squared_error_and_thrust_over_the_period():
    m = TrackingMetrics(0.01)
    for k in range(100):
        m.add(k * 10_000_000, (0.1, 0.0, 2.0), (0.0, 0.2, 2.0), 7.0)
    r = m.result()
    assert r.ise == pytest.approx((0.01 + 0.04) * 1.0)
    assert r.isci == pytest.approx(49.0 * 1.0)
    assert r.rms_error_m == pytest.approx((0.1, 0.2, 0.0))
    assert r.max_abs_error_m == pytest.approx((0.1, 0.2, 0.0))
    assert r.samples == 100 and r.duration_s == pytest.approx(1.0)


def test_isci_of_40_s_hover_matches_the_hand_computation():
    weight = 0.716 * 9.81
    r = compute_metrics(0.01, ((k * 10_000_000, (0, 0, 2), (0, 0, 2), weight) for k in range(4000)))
    assert r.isci == pytest.approx(1970.0, rel=2e-3)


def test_metrics_refuse_samples_out_of_order():
    m = TrackingMetrics(0.01)
    m.add(10, (0, 0, 0), (0, 0, 0), 0.0)
    with pytest.raises(ValueError, match='is not after'):
        m.add(10, (0, 0, 0), (0, 0, 0), 0.0)


def test_mixer_realises_thrust_and_torques_and_clips_to_motor_limits():
    vehicle = load_vehicle()
    mixer = Mixer(vehicle)
    u = (7.0, 0.01, -0.02, 0.003)
    speeds = np.array(mixer.rotor_speeds_rad_s(u[0], u[1:]))
    thrusts = vehicle.uniform('rotor_thrust_coefficients_n_s2') * speeds ** 2
    np.testing.assert_allclose(mixer.allocation @ thrusts, u, rtol=1e-12, atol=1e-15)
    # Positive yaw torque comes from the clockwise (front, back) rotors spinning faster.
    yaw_only = np.array(mixer.rotor_speeds_rad_s(7.0, (0.0, 0.0, 0.01)))
    assert yaw_only[0] > yaw_only[1] and yaw_only[2] > yaw_only[3]
    saturated = mixer.rotor_speeds_rad_s(100.0, (0.0, 0.0, 0.0))
    assert saturated == (vehicle.max_rotor_speed_rad_s,) * 4
    assert mixer.rotor_speeds_rad_s(0.0, (0.5, 0.0, 0.0))[3] == 0.0


def test_a_saturated_mixer_keeps_the_torques_and_gives_up_collective_thrust():
    vehicle = load_vehicle()
    mixer = Mixer(vehicle)
    t_max = vehicle.uniform('rotor_thrust_coefficients_n_s2') * vehicle.max_rotor_speed_rad_s ** 2

    def realised(u1, torque):
        speeds = np.array(mixer.rotor_speeds_rad_s(u1, torque))
        assert np.all((speeds >= 0.0) & (speeds <= vehicle.max_rotor_speed_rad_s))
        return mixer.allocation @ (vehicle.uniform('rotor_thrust_coefficients_n_s2') * speeds ** 2)
    # Near full thrust a pitch torque would push the back rotor past its maximum: the
    # collective gives way, the torque is realised in full.
    u = realised(4 * t_max - 0.1, (0.0, 0.2, 0.0))
    assert u[2] == pytest.approx(0.2, rel=1e-9) and u[0] < 4 * t_max - 0.1
    # No thrust asked but a roll torque: the collective rises just enough to give it, the
    # right rotor at zero and the left at 2 tau / l ... (front and back half of it).
    u = realised(0.0, (0.1, 0.0, 0.0))
    assert u[1] == pytest.approx(0.1, rel=1e-9)
    assert u[0] == pytest.approx(2 * 0.1 / vehicle.uniform('rotor_arm_lengths_m'), rel=1e-9)
    # More torque than the rotors' range: all torques scaled down together, none reversed.
    u = realised(7.0, (5.0, -5.0, 0.0))
    assert u[1] > 0.0 and u[2] < 0.0 and u[1] == pytest.approx(-u[2], rel=1e-9)



def test_a_bounded_boost_raises_the_collective_only_so_far_then_the_torques_give_way():
    vehicle = load_vehicle()
    boost_n = 1.0
    mixer = Mixer(vehicle, max_collective_boost_n=boost_n)
    arm = vehicle.uniform('rotor_arm_lengths_m')

    def realised(u1, torque):
        speeds = np.array(mixer.rotor_speeds_rad_s(u1, torque))
        assert np.all((speeds >= 0.0) & (speeds <= vehicle.max_rotor_speed_rad_s))
        return mixer.allocation @ (vehicle.uniform('rotor_thrust_coefficients_n_s2') * speeds ** 2)
    # Within the boost: the torque in full, the total raised just enough (2 tau / l).
    u = realised(0.0, (0.4 * boost_n * arm, 0.0, 0.0))
    assert u[1] == pytest.approx(0.4 * boost_n * arm, rel=1e-9)
    assert u[0] == pytest.approx(0.8 * boost_n, rel=1e-9)
    # Beyond it: the total rises by the boost and no more; the torques shrink together,
    # keeping their direction and ratio.
    u = realised(2.0, (2.0 * arm, -1.0 * arm, 0.0))
    assert u[0] == pytest.approx(2.0 + boost_n, rel=1e-9)
    assert 0.0 < u[1] < 2.0 * arm and u[2] < 0.0 and u[1] == pytest.approx(-2.0 * u[2], rel=1e-9)
    # Without saturation the boost changes nothing.
    free = Mixer(vehicle)
    torque = (0.01, -0.02, 0.003)
    assert mixer.rotor_speeds_rad_s(7.0, torque) == free.rotor_speeds_rad_s(7.0, torque)

def _point(t_ns, x=0.0):
    from fmfc_ros.model.trajectories import _sample
    return _sample(t_ns, (x, 0.0, 1.0), (0, 0, 0), (0, 0, 0), 0.0)


def test_reference_queue_holds_latest_point_and_new_trajectory_replaces_the_future():
    q = ReferenceQueue()
    assert q.at(0) is None
    q.push([_point(0, 0.0), _point(100, 1.0), _point(200, 2.0)])
    assert q.at(50).position_m[0] == 0.0
    assert q.at(150).position_m[0] == 1.0
    q.push([_point(180, 5.0)])          # replaces 200, keeps the point in force
    assert q.at(170).position_m[0] == 1.0
    assert q.at(1000).position_m[0] == 5.0
    assert q.covers(180) and not q.covers(181)


def test_soak_trajectory_repeats_its_square_lap_continuously():
    soak = load_trajectory('soak')
    ns = 1_000_000_000
    assert soak.duration_s == 600.0
    for t_s in (21.3, 27.0, 33.9, 39.99):
        a, b = soak.sample(int(t_s * ns)), soak.sample(int((t_s + 200.0) * ns))
        assert a.position_m == pytest.approx(b.position_m, abs=1e-9)
        assert a.velocity_m_s == pytest.approx(b.velocity_m_s, abs=1e-9)
    corners = [soak.sample(int(t * ns)).position_m for t in (60.0, 65.0, 70.0, 75.0, 80.0)]
    assert corners == [pytest.approx(c, abs=1e-9) for c in
                       [(0, 0, 1), (2, 0, 1), (2, 2, 1), (0, 2, 1), (0, 0, 1)]]
    # No jump where one lap ends and the next begins.
    before, after = soak.sample(int(59.99 * ns)), soak.sample(int(60.01 * ns))
    assert max(abs(x - y) for x, y in zip(before.position_m, after.position_m)) < 1e-3
    assert max(abs(x - y) for x, y in zip(before.acceleration_m_s2, after.acceleration_m_s2)) < 0.1


@pytest.mark.parametrize('name', ['square', 'soak'])
def test_the_waypoint_shortcut_gives_the_full_sums_bits(name):
    """SmoothWaypoints skips the terms of legs not started or finished (fast path); at
    every 5 ms of the trajectory and past its end, with and without the shortcut,
    each field is the same float, bit for bit (-0.0 included)."""
    import dataclasses
    trajectory = load_trajectory(name)
    assert trajectory._legs is not None        # the shortcut is in use for this one
    full = dataclasses.replace(trajectory)
    object.__setattr__(full, '_legs', None)
    fields = ('position_m', 'orientation_wxyz', 'velocity_m_s', 'angular_velocity_rad_s',
              'acceleration_m_s2', 'angular_acceleration_rad_s2')
    end_ns = int((trajectory.duration_s + 2.0) * 1e9)
    for stamp_ns in range(0, end_ns, 5_000_000):
        fast, slow = trajectory.sample(stamp_ns), full.sample(stamp_ns)
        for field in fields:
            a, b = getattr(fast, field), getattr(slow, field)
            assert [x.hex() for x in map(float, a)] == [x.hex() for x in map(float, b)], \
                (stamp_ns, field)
