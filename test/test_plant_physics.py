"""The plant core against physics: hover, vertical motion, motors, signs, conservation,
ground contact, wind and RK4 convergence."""
import math

import numpy as np
import pytest

from fmfc_ros.model.rotation import euler_zyx, quaternion_from_euler_zyx, rotation_matrix
from fmfc_ros.model.vehicle import load_vehicle, load_world
from sim_node.plant import Quadrotor
from sim_node.wind import AirVelocityWind, RotorsForceWind

MS = 1_000_000  # nanoseconds per millisecond


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


@pytest.fixture(scope='module')
def world():
    return load_world()


def hover_speed(vehicle, world):
    return vehicle.hover_rotor_speed_rad_s(world.gravity_m_s2)


def test_hover_speed_matches_analytic_value(vehicle, world):
    expected = math.sqrt(0.716 * 9.81 / (4 * 8.54858e-6))
    assert hover_speed(vehicle, world) == pytest.approx(expected, rel=1e-15)
    assert 452.0 < expected < 454.0


def test_hover_speed_holds_vehicle_still_for_10_s(vehicle, world):
    omega = hover_speed(vehicle, world)
    plant = Quadrotor(vehicle, world, initial_position_m=(1.0, -2.0, 2.0),
                      initial_rotor_speed_rad_s=[omega] * 4)
    for _ in range(1000):
        plant.advance([omega] * 4, 10 * MS)
    s = plant.state()
    assert s.stamp_ns == 10_000 * MS
    assert np.max(np.abs(s.position_m - [1.0, -2.0, 2.0])) < 1e-6
    assert np.max(np.abs(s.body_rate_rad_s)) < 1e-9


def test_constant_thrust_above_weight_gives_analytic_acceleration(vehicle, world):
    still_air = vehicle.scaled(body_drag_coefficient_n_s_m=(0.0, 0.0, 0.0))
    omega = 1.2 * hover_speed(vehicle, world)
    plant = Quadrotor(still_air, world, initial_position_m=(0.0, 0.0, 1.0),
                      initial_rotor_speed_rad_s=[omega] * 4)
    accel = 4 * vehicle.uniform('rotor_thrust_coefficients_n_s2') * omega ** 2 / vehicle.mass_kg - world.gravity_m_s2
    for _ in range(200):
        plant.advance([omega] * 4, 10 * MS)
    t = 2.0
    s = plant.state()
    assert accel == pytest.approx(0.44 * world.gravity_m_s2, rel=1e-12)
    assert s.velocity_world_m_s[2] == pytest.approx(accel * t, rel=1e-12)
    assert s.position_m[2] == pytest.approx(1.0 + 0.5 * accel * t ** 2, rel=1e-12)


def test_vertical_climb_with_airframe_drag_follows_exponential_solution(vehicle, world):
    omega = 1.2 * hover_speed(vehicle, world)
    plant = Quadrotor(vehicle, world, initial_position_m=(0.0, 0.0, 1.0),
                      initial_rotor_speed_rad_s=[omega] * 4)
    a0 = 4 * vehicle.uniform('rotor_thrust_coefficients_n_s2') * omega ** 2 / vehicle.mass_kg - world.gravity_m_s2
    k = vehicle.body_drag_coefficient_n_s_m[2] / vehicle.mass_kg
    for _ in range(300):
        plant.advance([omega] * 4, 10 * MS)
    t = 3.0
    v = a0 / k * (1 - math.exp(-k * t))
    z = 1.0 + a0 / k * (t - (1 - math.exp(-k * t)) / k)
    s = plant.state()
    assert s.velocity_world_m_s[2] == pytest.approx(v, rel=1e-10)
    assert s.position_m[2] == pytest.approx(z, rel=1e-10)


@pytest.mark.parametrize('direction', ['up', 'down'])
def test_motor_step_reaches_63_percent_at_its_time_constant(vehicle, world, direction):
    tau = (vehicle.motor_time_constant_up_s if direction == 'up'
           else vehicle.motor_time_constant_down_s)
    start, target = (0.0, 500.0) if direction == 'up' else (500.0, 0.0)
    plant = Quadrotor(vehicle, world, physics_rate_hz=4000, initial_position_m=(0, 0, 5.0),
                      initial_rotor_speed_rad_s=[start] * 4, ground_contact=False)
    plant.advance([target] * 4, int(round(tau * 1e9)))
    reached = (plant.state().rotor_speed_rad_s - start) / (target - start)
    np.testing.assert_allclose(reached, 1 - math.exp(-1), rtol=1e-12)
    assert 0.632 < reached[0] < 0.633


def test_motor_speed_command_is_clipped_to_the_limits(vehicle, world):
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 5.0), ground_contact=False)
    plant.advance([2000.0, -50.0, 838.0, 0.0], 1000 * MS)
    speeds = plant.state().rotor_speed_rad_s
    assert speeds[0] == pytest.approx(vehicle.max_rotor_speed_rad_s, rel=1e-9)
    assert speeds[1] == 0.0
    assert np.all(speeds <= vehicle.max_rotor_speed_rad_s)


def _body_rate_after(vehicle, world, delta, duration_ms=50):
    """Body rate after a short burst with rotor speeds hover + delta (rad/s)."""
    omega = hover_speed(vehicle, world)
    speeds = np.full(4, omega) + np.asarray(delta, dtype=float)
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 5.0),
                      initial_rotor_speed_rad_s=speeds)
    plant.advance(speeds, duration_ms * MS)
    return plant.state().body_rate_rad_s


def test_raising_left_rotor_over_right_rolls_positive(vehicle, world):
    # Paper: M_phi = l (T2 - T4); rotors 2 and 4 are indices 1 (left) and 3 (right).
    p, q, r = _body_rate_after(vehicle, world, [0, 20, 0, -20])
    assert p > 0.1 and abs(q) < 1e-3 * p


def test_raising_back_rotor_over_front_pitches_positive(vehicle, world):
    # Paper: M_theta = l (T3 - T1); rotors 3 and 1 are indices 2 (back) and 0 (front).
    p, q, r = _body_rate_after(vehicle, world, [-20, 0, 20, 0])
    assert q > 0.1 and abs(p) < 1e-3 * q


def test_spinning_clockwise_rotors_faster_yaws_positive(vehicle, world):
    # RotorS turns front and back clockwise (direction -1): their drag torque on the body
    # is +C_m T about z, so raising them yaws the vehicle counter-clockwise (positive).
    assert vehicle.rotor_directions == (-1, 1, -1, 1)
    p, q, r = _body_rate_after(vehicle, world, [20, -20, 20, -20])
    assert r > 0.01 and abs(p) < 1e-6 and abs(q) < 1e-6


def test_positive_pitch_tilts_thrust_towards_plus_x(vehicle, world):
    omega = hover_speed(vehicle, world)
    q = quaternion_from_euler_zyx(0.0, 0.1, 0.0)
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 5.0), initial_orientation_wxyz=q,
                      initial_rotor_speed_rad_s=[omega] * 4)
    plant.advance([omega] * 4, 100 * MS)
    assert plant.state().velocity_world_m_s[0] > 0.05


def test_body_frame_twist_is_the_world_velocity_rotated_into_the_body(vehicle, world):
    yaw90 = quaternion_from_euler_zyx(0.0, 0.0, math.pi / 2)
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 5.0), initial_orientation_wxyz=yaw90,
                      initial_velocity_world_m_s=(1.0, 0.0, 0.0), ground_contact=False)
    odom = plant.state().ground_truth()
    # Facing world +y, moving along world +x is moving to the body's right (-y in FLU).
    np.testing.assert_allclose(odom.linear_velocity_body_m_s, [0.0, -1.0, 0.0], atol=1e-15)
    r = rotation_matrix(*odom.orientation_wxyz)
    np.testing.assert_allclose(r @ np.array(odom.linear_velocity_body_m_s), [1.0, 0.0, 0.0],
                               atol=1e-15)


def test_rotation_matrix_is_zyx_euler_matrix():
    roll, pitch, yaw = 0.3, -0.2, 1.1
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    q = quaternion_from_euler_zyx(roll, pitch, yaw)
    np.testing.assert_allclose(rotation_matrix(*q), rz @ ry @ rx, atol=1e-15)
    np.testing.assert_allclose(euler_zyx(*q), (roll, pitch, yaw), atol=1e-15)


def test_torque_free_tumbling_conserves_angular_momentum_and_unit_quaternion(vehicle, world):
    body = vehicle.scaled(inertia_kg_m2=(0.007, 0.009, 0.012), body_drag_coefficient_n_s_m=(0, 0, 0),
                          rotor_drag_coefficient_n_s2_m=0.0, rolling_moment_coefficient_n_s2=0.0)
    j = np.diag(body.inertia_kg_m2)
    plant = Quadrotor(body, world, initial_position_m=(0, 0, 100.0),
                      initial_body_rate_rad_s=(0.3, 2.0, 0.5), ground_contact=False)

    def momentum_world(s):
        return rotation_matrix(*s.orientation_wxyz) @ (j @ s.body_rate_rad_s)

    def energy(s):
        return 0.5 * s.body_rate_rad_s @ j @ s.body_rate_rad_s

    s0 = plant.state()
    worst_norm = 0.0
    for _ in range(600):
        plant.advance([0.0] * 4, 100 * MS)
        s = plant.state()
        worst_norm = max(worst_norm, abs(np.linalg.norm(s.orientation_wxyz) - 1.0))
    l0, l1 = momentum_world(s0), momentum_world(s)
    assert plant.stamp_ns == 60_000 * MS
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-8
    assert abs(energy(s) - energy(s0)) / energy(s0) < 1e-8
    assert worst_norm < 1e-14
    # It really tumbled (an intermediate-axis rotation), so the check is not trivial.
    assert np.linalg.norm(s.body_rate_rad_s - s0.body_rate_rad_s) > 0.1


def test_resting_on_the_ground_for_10_s_moves_nothing(vehicle, world):
    plant = Quadrotor(vehicle, world, initial_position_m=(0.5, 0.5, 0.06))
    assert plant.landed
    before = plant.state()
    below_weight = 0.95 * hover_speed(vehicle, world)
    for _ in range(1000):
        plant.advance([below_weight] * 4, 10 * MS)
    after = plant.state()
    assert after.landed
    np.testing.assert_array_equal(after.position_m, before.position_m)
    np.testing.assert_array_equal(after.velocity_world_m_s, 0.0)
    np.testing.assert_array_equal(after.orientation_wxyz, before.orientation_wxyz)


def test_resting_vehicle_takes_off_when_thrust_exceeds_weight(vehicle, world):
    omega = 1.05 * hover_speed(vehicle, world)
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 0.06),
                      initial_rotor_speed_rad_s=[omega] * 4)
    plant.advance([omega] * 4, 1000 * MS)
    s = plant.state()
    assert not s.landed
    assert s.position_m[2] > 0.06 + 0.2


def test_descending_vehicle_lands_and_stays_level(vehicle, world):
    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 0.5),
                      initial_orientation_wxyz=quaternion_from_euler_zyx(0.05, 0.0, 0.7))
    plant.advance([0.0] * 4, 1000 * MS)
    s = plant.state()
    assert s.landed
    assert s.position_m[2] == pytest.approx(0.06, abs=1e-12)
    roll, pitch, yaw = euler_zyx(*s.orientation_wxyz)
    assert abs(roll) < 1e-12 and abs(pitch) < 1e-12 and yaw == pytest.approx(0.7, abs=1e-2)


def test_payload_raises_hover_speed_as_square_root_of_mass(vehicle, world):
    heavy = vehicle.scaled(mass_kg=vehicle.mass_kg + 0.3)
    ratio = hover_speed(heavy, world) / hover_speed(vehicle, world)
    assert ratio == pytest.approx(math.sqrt(1.016 / 0.716), rel=1e-14)
    # The heavy vehicle holds still at its own hover speed and sinks at the nominal one.
    for speed, sinks in ((hover_speed(heavy, world), False), (hover_speed(vehicle, world), True)):
        plant = Quadrotor(heavy, world, initial_position_m=(0, 0, 2.0),
                          initial_rotor_speed_rad_s=[speed] * 4)
        plant.advance([speed] * 4, 1000 * MS)
        dz = plant.state().position_m[2] - 2.0
        assert (dz < -0.5) if sinks else (abs(dz) < 1e-9)


def test_steady_wind_pushes_hovering_vehicle_downwind_through_drag(vehicle, world):
    omega = hover_speed(vehicle, world)
    wind = AirVelocityWind((3.0, 0.0, 0.0), (0.0, 0.0, 0.0), 20.0, (0.0, 0.0, 0.0), 1.0, ())
    plant = Quadrotor(vehicle, world, wind=wind, physics_rate_hz=4000,
                      initial_position_m=(0, 0, 2.0), initial_rotor_speed_rad_s=[omega] * 4)
    plant.advance([omega] * 4, 1 * MS)
    s = plant.state()
    drag_per_m_s = 4 * omega * vehicle.rotor_drag_coefficient_n_s2_m + vehicle.body_drag_coefficient_n_s_m[0]
    expected_accel = drag_per_m_s * 3.0 / vehicle.mass_kg
    assert s.velocity_world_m_s[0] / 1e-3 == pytest.approx(expected_accel, rel=1e-3)
    # The rolling moment (about body x, from the x wind) only starts to tilt the vehicle.
    assert abs(s.velocity_world_m_s[1]) < 1e-6 * abs(s.velocity_world_m_s[0])


def test_rotors_force_wind_applies_its_force_and_gust(vehicle, world):
    omega = hover_speed(vehicle, world)
    wind = RotorsForceWind(0.5, (0.0, 1.0, 0.0), 1.0, (1.0, 0.0, 0.0), 0.1, 0.1, (0.0, 0.0, 0.0))
    plant = Quadrotor(vehicle, world, wind=wind, initial_position_m=(0, 0, 2.0),
                      initial_rotor_speed_rad_s=[omega] * 4)
    plant.advance([omega] * 4, 10 * MS)
    v = plant.state().velocity_world_m_s
    assert v[1] == pytest.approx(0.5 / vehicle.mass_kg * 0.01, rel=1e-2)
    assert abs(v[0]) < 1e-9  # the gust starts at 0.1 s
    air, force = wind.sample(np.array([0.05, 0.15, 0.25]))
    np.testing.assert_allclose(force[:, 0], [0.0, 1.0, 0.0])


def _aggressive_open_loop_end_state(vehicle, world, physics_rate_hz):
    """5 s of large, varying differential rotor commands (changed every 10 ms) in the air."""
    omega = hover_speed(vehicle, world)
    plant = Quadrotor(vehicle, world, physics_rate_hz=physics_rate_hz,
                      initial_position_m=(0, 0, 50.0), initial_rotor_speed_rad_s=[omega] * 4,
                      ground_contact=False)
    phases = np.array([0.0, 1.3, 2.1, 4.0])
    for k in range(500):
        t = k * 0.01
        command = omega + 60.0 * np.sin(2 * math.pi * 0.7 * t + phases) + 40.0 * math.sin(3.1 * t)
        plant.advance(command, 10 * MS)
    s = plant.state()
    return np.concatenate([s.position_m, s.velocity_world_m_s, s.orientation_wxyz, s.body_rate_rad_s])


def test_halving_the_step_reduces_the_error_by_rk4s_factor_16(vehicle, world):
    reference = _aggressive_open_loop_end_state(vehicle, world, 16000)
    errors = [np.linalg.norm(_aggressive_open_loop_end_state(vehicle, world, rate) - reference)
              for rate in (500, 1000, 2000)]
    end = _aggressive_open_loop_end_state(vehicle, world, 1000)
    assert np.linalg.norm(end[10:13]) > 1.0  # the manoeuvre is aggressive: rates above 1 rad/s
    for coarse, fine in zip(errors, errors[1:]):
        assert 12.0 < coarse / fine < 20.0, errors
