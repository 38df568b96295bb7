"""mav_control_rw's PID attitude controller (fmfc_ros/control/mav_attitude.py): its formula,
its allocation against the project's mixer and plant, its limits and refusals, and a
closed-loop roll on the plant."""
import math
import re

import numpy as np
import pytest

from fmfc_ros.control.factory import make_attitude_controller
from fmfc_ros.control.mav_attitude import (ALLOCATION, ALLOCATION_ROTOR_DIRECTIONS, MAV_PID_SPECS,
                                           MavPidAttitudeController, MavPidGains)
from fmfc_ros.control.mixer import Mixer
from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.loops.attitude import check_attitude_inputs
from fmfc_ros.graph.node_types import node_type
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.rotation import euler_zyx, quaternion_from_euler_zyx
from fmfc_ros.model.samples import AttitudeThrustCommand, OdometrySample
from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.config import SimConfig
from sim_node.plant import Quadrotor

MS = 1_000_000
WHERE = 'test'


@pytest.fixture(scope='module')
def graph_params():
    return node_parameters(RunSpec())


@pytest.fixture(scope='module')
def base(graph_params):
    return dict(graph_params['attitude_controller'])


@pytest.fixture(scope='module')
def vehicle(base):
    return VehicleParams.from_params(base, WHERE)


@pytest.fixture(scope='module')
def world(base):
    return World.from_params(base, WHERE)


# Distinct gains, so that a gain used on the wrong axis or term shows.
DISTINCT = {'mav_pid.roll_gain': 60.0, 'mav_pid.pitch_gain': 50.0, 'mav_pid.roll_int_gain': 1.0,
            'mav_pid.pitch_int_gain': 2.0, 'mav_pid.p_gain': 25.0, 'mav_pid.q_gain': 22.0,
            'mav_pid.r_gain': 3.0, 'mav_pid.max_integrator_error': 0.6}


def controller(base, **gains):
    return MavPidAttitudeController({**base, **DISTINCT, **gains}, WHERE)


def odom(stamp_ns, roll=0.0, pitch=0.0, yaw=0.0, rates=(0.0, 0.0, 0.0)):
    return OdometrySample(stamp_ns, (0.0, 0.0, 2.0), quaternion_from_euler_zyx(roll, pitch, yaw),
                          (0.0, 0.0, 0.0), tuple(rates))


def command(roll=0.0, pitch=0.0, thrust=7.0, yaw_rate=0.0, yaw=0.0):
    return AttitudeThrustCommand(0, roll, pitch, yaw, thrust, yaw_rate)


def realised(vehicle, speeds):
    """K A w^2: (torque x, y, z, thrust) the rotors give, in the controller's model."""
    l, kf, km = vehicle.uniform('rotor_arm_lengths_m'), vehicle.uniform('rotor_thrust_coefficients_n_s2'), vehicle.uniform('rotor_moment_constants_m')
    return np.diag([l * kf, l * kf, kf * km, kf]) @ ALLOCATION @ np.square(speeds)


def weight_n(vehicle, world):
    return vehicle.mass_kg * world.gravity_m_s2


def test_configured_gains_are_mav_control_rw_hummingbird(base):
    # PID_attitude_hummingbird.yaml of mav_lowlevel_attitude_controller.
    assert MavPidGains.from_params(base, WHERE) == MavPidGains(60.0, 60.0, 1.0, 1.0, 25.0, 22.0,
                                                               1.0, 0.6)


def test_interface_mirrors_todays_controller(base):
    c = MavPidAttitudeController(base, WHERE)
    assert c.name == 'mav_pid'
    c.update(odom(0, roll=0.01), command(roll=0.05))
    assert set(c.internals()) == set(c.internal_names)
    assert all(isinstance(v, float) for v in c.integral) and len(c.integral) == 2


def test_integrator_adds_the_raw_error_once_per_call_whatever_the_period(base):
    fast, slow = controller(base), controller(base)
    for k in range(1, 4):
        fast.update(odom(k * 10 * MS), command(roll=0.1, pitch=-0.05))
        slow.update(odom(k * 50 * MS), command(roll=0.1, pitch=-0.05))
        assert fast.integral == pytest.approx([0.1 * k, -0.05 * k], abs=1e-12)
        assert slow.integral == fast.integral


def test_integrator_clamps_at_max_integrator_error(base):
    c = controller(base, **{'mav_pid.max_integrator_error': 0.5})
    seen = []
    for k in range(1, 6):
        c.update(odom(k * 10 * MS), command(roll=0.2, pitch=-0.3))
        seen.append(list(c.integral))
    np.testing.assert_allclose(seen, [[0.2, -0.3], [0.4, -0.5], [0.5, -0.5], [0.5, -0.5],
                                      [0.5, -0.5]], atol=1e-12)
    # Back down from the clamp at once: the clamp is on the sum, not on a hidden state.
    c.update(odom(60 * MS), command(roll=-0.1, pitch=0.1))
    assert c.integral == pytest.approx([0.4, -0.4], abs=1e-12)


def test_angular_acceleration_formula_on_hand_computed_inputs(base):
    c = controller(base)
    state = dict(roll=0.05, pitch=-0.02, yaw=0.7, rates=(0.2, -0.1, 0.3))
    cmd = command(roll=0.15, pitch=-0.07, yaw_rate=0.5, yaw=1.0)
    c.update(odom(10 * MS, **state), cmd)
    # e = (0.10, -0.05); I = e; a_x = 60*0.1 - 25*0.2 + 1*0.1; a_y = 50*(-0.05) - 22*(-0.1)
    # + 2*(-0.05); a_z = 3*(0.5 - 0.3).
    expected = {'angular_acceleration_x_rad_s2': 1.1, 'angular_acceleration_y_rad_s2': -0.4,
                'angular_acceleration_z_rad_s2': 0.6, 'error_roll_rad': 0.1,
                'error_pitch_rad': -0.05, 'error_yaw_rate_rad_s': 0.2,
                'integral_roll_rad': 0.1, 'integral_pitch_rad': -0.05}
    assert c.internals() == pytest.approx(expected, abs=1e-12)
    c.update(odom(20 * MS, **state), cmd)          # I = 2 e
    assert c.angular_acceleration_rad_s2 == pytest.approx((1.2, -0.5, 0.6), abs=1e-12)


def test_desired_yaw_angle_is_ignored(base):
    a, b = controller(base), controller(base)
    state = dict(roll=0.05, yaw=0.7, rates=(0.2, -0.1, 0.3))
    out_a = a.update(odom(MS, **state), command(roll=0.1, yaw_rate=0.4, yaw=0.0))
    out_b = b.update(odom(MS, **state), command(roll=0.1, yaw_rate=0.4, yaw=2.5))
    assert out_a == out_b


def test_allocation_realises_the_commanded_thrust_and_torques(base, vehicle, world):
    c = controller(base)
    rates = np.array([0.4, -0.3, 0.8])
    thrust = weight_n(vehicle, world)
    speeds = c.update(odom(MS, roll=0.02, pitch=-0.01, rates=rates),
                      command(roll=0.05, pitch=0.03, thrust=thrust, yaw_rate=0.5)).rotor_speed_rad_s
    assert min(speeds) > 0.0 and max(speeds) < vehicle.max_rotor_speed_rad_s   # unclipped
    j = np.diag(vehicle.inertia_kg_m2)
    a = np.array(c.angular_acceleration_rad_s2)
    torque = j @ (a - np.linalg.solve(j, np.cross(rates, j @ rates)))
    np.testing.assert_allclose(realised(vehicle, speeds), [*torque, thrust], rtol=1e-9, atol=1e-12)


def test_allocation_agrees_with_the_project_mixer_for_the_configured_rotor_directions(vehicle):
    # The same rotor thrusts give the same torques in A's model and in the Mixer's (which
    # builds its matrix from the rotor positions and the configured spin directions).
    assert tuple(vehicle.rotor_directions) == ALLOCATION_ROTOR_DIRECTIONS
    mixer = Mixer(vehicle)
    kf = vehicle.uniform('rotor_thrust_coefficients_n_s2')
    rng = np.random.default_rng(3)
    for speeds in rng.uniform(200.0, 800.0, size=(20, 4)):
        thrust, tx, ty, tz = mixer.allocation @ (kf * np.square(speeds))
        np.testing.assert_allclose(realised(vehicle, speeds), [tx, ty, tz, thrust], rtol=1e-12)
    # Row by row: A's yaw row is minus the spin directions, as the Mixer's is.
    np.testing.assert_allclose(ALLOCATION[2] * vehicle.uniform('rotor_moment_constants_m'), mixer.allocation[3])


def test_refuses_a_vehicle_whose_rotor_directions_do_not_match_the_allocation(base):
    with pytest.raises(ParameterError, match=r"vehicle\.rotors\.\*.*directions \[1, -1, 1, -1\]"
                                             r".*use the pid attitude controller"):
        MavPidAttitudeController({**base, 'vehicle.rotors.direction': [1, -1, 1, -1]}, WHERE)


def test_refuses_a_hexacopter_and_an_x_layout(base):
    firefly = node_type('attitude_controller').defaults('firefly', 'firefly')
    with pytest.raises(ParameterError, match=r'6 rotors .*fixed "\+" allocation'):
        MavPidAttitudeController({**firefly, 'controller_type': 'mav_pid'}, WHERE)
    x_layout = [0.785398163397, 2.35619449019, -2.35619449019, -0.785398163397]
    with pytest.raises(ParameterError, match=r'4 rotors at \[0.7854'):
        MavPidAttitudeController({**base, 'vehicle.rotors.angle_rad': x_layout}, WHERE)


def test_cross_term_is_subtracted_as_published(base, vehicle, world):
    # No feedback gains and zero errors: a = 0, so only -J^-1 (w x J w) is left.
    zero = {f'mav_pid.{n}': 0.0 for n in ('p_gain', 'q_gain', 'r_gain', 'roll_int_gain',
                                           'pitch_int_gain')}
    c = controller(base, **zero)
    thrust = weight_n(vehicle, world)
    speeds = c.update(odom(MS, rates=(1.0, 0.0, 2.0)), command(thrust=thrust)).rotor_speed_rad_s
    assert c.angular_acceleration_rad_s2 == (0.0, 0.0, 0.0)
    # w x J w = (0, p r (Jx - Jz), 0) = (0, 2 (0.007 - 0.012), 0) = (0, -0.01, 0) N m; the
    # published controller asks for -(w x J w), Euler's equation would need +.
    assert vehicle.inertia_kg_m2 == (0.007, 0.007, 0.012)
    np.testing.assert_allclose(realised(vehicle, speeds), [0.0, 0.01, 0.0, thrust], atol=1e-12)


def test_negative_speed_squared_is_clipped_to_zero(base):
    c = controller(base)
    speeds = c.update(odom(MS), command(roll=1.0, thrust=1.0)).rotor_speed_rad_s
    unclipped = c.rotor_speeds_squared(c.angular_acceleration_rad_s2, 1.0)
    assert unclipped[3] < 0.0 and speeds[3] == 0.0          # right rotor
    # The others keep their own speed (no redistribution).
    for i in (0, 1, 2):
        assert unclipped[i] > 0.0 and speeds[i] == pytest.approx(math.sqrt(unclipped[i]), rel=1e-12)


def test_speeds_are_limited_to_the_motor_maximum(base, vehicle):
    c = controller(base)
    too_much = 2.0 * vehicle.max_total_thrust_n()
    speeds = c.update(odom(MS), command(thrust=too_much)).rotor_speed_rad_s
    assert speeds == (vehicle.max_rotor_speed_rad_s,) * 4
    assert c.rotor_speeds_rad_s(too_much) == speeds


def test_zero_thrust_stops_the_rotors_and_resets_the_integrators(base):
    c = controller(base)
    for k in range(1, 4):
        c.update(odom(k * MS), command(roll=0.1, pitch=0.1))
    assert c.integral == pytest.approx([0.3, 0.3])
    for k, thrust in ((4, 0.0), (5, -1.0)):
        out = c.update(odom(k * MS), command(roll=0.1, pitch=0.1, thrust=thrust))
        assert out.rotor_speed_rad_s == (0.0, 0.0, 0.0, 0.0) and c.integral == [0.0, 0.0]
    c.update(odom(6 * MS), command(roll=0.1, pitch=0.1))
    assert c.integral == pytest.approx([0.1, 0.1])            # starts afresh


def _body_rate_after(vehicle, world, speeds, duration_ms=50):
    plant = Quadrotor(vehicle, world, initial_position_m=(0.0, 0.0, 5.0),
                      initial_rotor_speed_rad_s=speeds, ground_contact=False)
    plant.advance(speeds, duration_ms * MS)
    return plant.state().body_rate_rad_s


def test_positive_roll_command_when_level_spins_left_rotor_faster_than_right(base, vehicle, world):
    c = MavPidAttitudeController(base, WHERE)
    hover = command(roll=0.1, thrust=weight_n(vehicle, world))
    speeds = c.update(odom(MS), hover).rotor_speed_rad_s
    front, left, back, right = speeds
    assert left > right + 1.0 and front == pytest.approx(back, rel=1e-12)
    # Roll positive is a rotation about +x (FLU): the plant rolls that way with these speeds.
    p, q, r = _body_rate_after(vehicle, world, speeds)
    assert p > 0.05 and abs(q) < 1e-3 * p and abs(r) < 1e-3 * p


def test_yaw_rate_above_r_spins_the_clockwise_pair_faster_and_yaws_positive(base, vehicle, world):
    c = MavPidAttitudeController(base, WHERE)
    hover = command(thrust=weight_n(vehicle, world), yaw_rate=1.0)
    speeds = c.update(odom(MS), hover).rotor_speed_rad_s
    assert c.angular_acceleration_rad_s2[2] > 0.0
    clockwise = [s for s, d in zip(speeds, vehicle.rotor_directions) if d == -1]
    counter = [s for s, d in zip(speeds, vehicle.rotor_directions) if d == +1]
    assert min(clockwise) > max(counter) + 1.0
    # As test_plant_physics' clockwise-rotors-faster test: the plant yaws positive.
    p, q, r = _body_rate_after(vehicle, world, speeds)
    assert r > 0.01 and abs(p) < 1e-6 and abs(q) < 1e-6


@pytest.mark.parametrize('sample, cmd, message', [
    (OdometrySample(MS, (0, 0, 2), (math.nan, 0, 0, 0), (0, 0, 0), (0, 0, 0)), command(),
     'odometry orientation contains a non-finite'),
    (OdometrySample(MS, (0, 0, 2), (0, 0, 0, 0), (0, 0, 0), (0, 0, 0)), command(),
     'odometry orientation has norm 0'),
    (OdometrySample(MS, (0, 0, 2), (1.1, 0, 0, 0), (0, 0, 0), (0, 0, 0)), command(),
     'odometry orientation has norm 1.1'),
    (OdometrySample(MS, (0, 0, 2), (1, 0, 0, 0), (0, 0, 0), (0, math.inf, 0)), command(),
     'odometry angular velocity contains a non-finite'),
    (odom(MS), command(thrust=math.nan), 'attitude/thrust command contains a non-finite'),
    (odom(MS), command(yaw_rate=-math.inf), 'attitude/thrust command contains a non-finite'),
    (odom(0), command(), 'odometry stamp 0 ns is not after the last one'),
])
def test_bad_input_raises_invalid_input_error_and_changes_nothing(base, sample, cmd, message):
    """The attitude loop's checks of every law's inputs (on the fields mav_pid uses), then
    the law's own (its integrators count samples: a stamp not after the last)."""
    c = controller(base)
    first = c.update(odom(0, roll=-0.05), command(roll=0.1))
    integral = list(c.integral)
    with pytest.raises(InvalidInputError, match=re.escape(message)):
        check_attitude_inputs(sample, cmd, c.command_fields)
        c.update(sample, cmd)
    assert c.integral == integral
    assert c.hold_command(2 * MS).rotor_speed_rad_s == first.rotor_speed_rad_s


@pytest.mark.parametrize('name', [s.name for s in MAV_PID_SPECS])
@pytest.mark.parametrize('value, reason', [(-1.0, 'is out of range'), (math.nan, 'is not finite'),
                                           ('fast', 'is not a number'), (None, 'missing')])
def test_bad_gain_raises_parameter_error_naming_it(base, name, value, reason):
    params = {**base}
    if value is None:
        del params[name]
    else:
        params[name] = value
    pattern = (re.escape(f"missing parameter '{name}'") if value is None
               else re.escape(f"parameter '{name}' = ") + '.*' + reason)
    with pytest.raises(ParameterError, match=pattern):
        MavPidAttitudeController(params, WHERE)


def test_pure_thrust_gives_equal_speeds_as_todays_mixer(base, vehicle):
    mav = MavPidAttitudeController(base, WHERE)
    today = make_attitude_controller(base, WHERE)
    for thrust in (0.0, -1.0, 3.0, 7.0, 20.0, 2.0 * vehicle.max_total_thrust_n()):
        expected = min(math.sqrt(max(thrust, 0.0) / (4.0 * vehicle.uniform('rotor_thrust_coefficients_n_s2'))),
                       vehicle.max_rotor_speed_rad_s)
        assert mav.rotor_speeds_rad_s(thrust) == pytest.approx((expected,) * 4, rel=1e-12)
        assert today.rotor_speeds_rad_s(thrust) == today.mixer.rotor_speeds_rad_s(thrust, (0, 0, 0))
        assert today.rotor_speeds_rad_s(thrust) == pytest.approx((expected,) * 4, rel=1e-12)


def test_closed_loop_roll_converges_to_the_command_on_the_plant(graph_params, base, vehicle, world):
    """1.2 x weight and roll_d = 0.1 rad from rest 5 m up (rotors stopped at t = 0):
    measured here, the roll crosses 0.1 rad at 1.0 s and peaks at 0.1044 rad (1.4 s)."""
    sim = {**graph_params['sim_node'], 'initial_position_m': [0.0, 0.0, 5.0]}
    config = SimConfig.from_params(sim, WHERE)
    plant = config.build_plant()
    c = MavPidAttitudeController(base, WHERE)
    thrust = 1.2 * weight_n(vehicle, world)
    t_s, roll = [], []
    for _ in range(400):
        o = plant.state().ground_truth()
        t_s.append(o.stamp_ns / 1e9)
        roll.append(euler_zyx(*o.orientation_wxyz)[0])
        cmd = AttitudeThrustCommand(o.stamp_ns, 0.1, 0.0, 0.0, thrust, 0.0)
        plant.advance(c.update(o, cmd).rotor_speed_rad_s, config.control_period_ns)
    t_s, roll = np.array(t_s), np.array(roll)
    assert not plant.landed
    after = roll[t_s >= 2.0]
    assert after.size == 200 and np.max(np.abs(after - 0.1)) <= 0.05 * 0.1
