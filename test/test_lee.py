"""RotorS's Lee controller (fmfc_ros/control/lee.py): both stages against their equations on
known states (hover, a pure yaw error, a tilt, a lateral error), the lossless cut between
them (R_des through Z-Y-X angles), the RotorS gains, the registration and the pairing of
the two stages, and bumpless swaps in the engine."""
import math
from importlib.metadata import entry_points

import numpy as np
import pytest

from fmfc_ros.control import builtins, registry
from fmfc_ros.control.factory import make_attitude_controller, make_position_controller
from fmfc_ros.control.lee import (LeeAttitudeController, LeePositionController,
                                  desired_rotation)
from fmfc_ros.engine.flight import simulate
from fmfc_ros.graph.run_spec import RunSpec, node_parameters, run_names
from fmfc_ros.model.rotation import (euler_zyx_of_matrix, matrix_from_euler_zyx,
                                     quaternion_from_euler_zyx, rotation_matrix, yaw_quaternion)
from fmfc_ros.model.samples import AttitudeThrustCommand, OdometrySample, ReferenceSample
from fmfc_ros.model.vehicle import VehicleParams, World
from fmfc_ros.params.files import ParameterError

MS = 1_000_000
WHERE = 'test'
ZERO = (0.0, 0.0, 0.0)

# rotors_simulator, rotors_gazebo/resource/lee_controller_hummingbird.yaml.
ROTORS_HUMMINGBIRD = {'lee.position_gain': [4.0, 4.0, 4.0], 'lee.velocity_gain': [2.2, 2.2, 2.2],
                      'lee.attitude_gain': [0.7, 0.7, 0.035],
                      'lee.angular_rate_gain': [0.1, 0.1, 0.025]}


@pytest.fixture(scope='module')
def params():
    return node_parameters(RunSpec(controller='lee'))


@pytest.fixture(scope='module')
def position_params(params):
    return dict(params['position_controller'])


@pytest.fixture(scope='module')
def attitude_params(params):
    return dict(params['attitude_controller'])


@pytest.fixture(scope='module')
def vehicle(attitude_params):
    return VehicleParams.from_params(attitude_params, WHERE)


@pytest.fixture(scope='module')
def gravity(attitude_params):
    return World.from_params(attitude_params, WHERE).gravity_m_s2


def position(position_params, **values):
    return make_position_controller({**position_params, **values}, WHERE)


def attitude(attitude_params, **values):
    return LeeAttitudeController({**attitude_params, **values}, WHERE)


def odom(stamp_ns=10 * MS, p=(0.0, 0.0, 2.0), roll=0.0, pitch=0.0, yaw=0.0, v_body=ZERO,
         rates=ZERO):
    return OdometrySample(stamp_ns, p, quaternion_from_euler_zyx(roll, pitch, yaw), v_body, rates)


def reference(p=(0.0, 0.0, 2.0), yaw=0.0, v=ZERO, a=ZERO, yaw_rate=0.0):
    return ReferenceSample(0, p, yaw_quaternion(yaw), v, (0.0, 0.0, yaw_rate), a, ZERO)


def command(roll=0.0, pitch=0.0, yaw=0.0, thrust=7.0, yaw_rate=0.0):
    return AttitudeThrustCommand(0, roll, pitch, yaw, thrust, yaw_rate)


# -- configuration and registration ---------------------------------------------------------
def test_the_hummingbird_gains_are_rotors_and_both_stages_are_chosen(params):
    for node in ('position_controller', 'attitude_controller'):
        assert params[node]['controller_type'] == 'lee'
    for name, value in ROTORS_HUMMINGBIRD.items():
        node = 'position_controller' if name.split('.')[1] in ('position_gain', 'velocity_gain') \
            else 'attitude_controller'
        assert params[node][name] == value, name


def test_lee_is_registered_in_both_groups_and_installed_as_entry_points():
    assert 'lee' in registry.position_controller_names()
    assert 'lee' in registry.attitude_controller_names()
    assert registry.position_controller_class('lee', WHERE) is LeePositionController
    assert registry.attitude_controller_class('lee', WHERE) is LeeAttitudeController
    for group, table in ((builtins.POSITION_GROUP, builtins.POSITION_CONTROLLERS),
                         (builtins.ATTITUDE_GROUP, builtins.ATTITUDE_CONTROLLERS)):
        installed = {ep.name: ep.value for ep in entry_points(group=group)}
        assert installed.get('lee') == table['lee'], group


def test_choosing_lee_chooses_its_attitude_stage_unless_the_run_names_one():
    assert run_names(node_parameters(RunSpec(controller='lee')))['attitude_controller'] == 'lee'
    explicit = RunSpec(controller='lee', overrides={'attitude_controller': {'controller_type': 'pid'}})
    assert run_names(node_parameters(explicit))['attitude_controller'] == 'pid'
    for other in ('fipd', 'ipd', 'fuzzy_pid', None):
        assert run_names(node_parameters(RunSpec(controller=other)))['attitude_controller'] == 'pid'


@pytest.mark.parametrize('name', ['lee.position_gain', 'lee.velocity_gain'])
def test_a_bad_position_gain_is_refused_naming_it(position_params, name):
    with pytest.raises(ParameterError, match=f"parameter '{name}' = .*out of range"):
        position(position_params, **{name: [1.0, -1.0, 1.0]})


@pytest.mark.parametrize('name', ['lee.attitude_gain', 'lee.angular_rate_gain'])
def test_a_bad_attitude_gain_is_refused_naming_it(attitude_params, name):
    with pytest.raises(ParameterError, match=f"parameter '{name}' = .*"):
        attitude(attitude_params, **{name: [0.1, 0.1]})


# -- the position stage ----------------------------------------------------------------------
def test_hover_at_the_reference_asks_for_the_weight_level(position_params, vehicle, gravity):
    c = position(position_params)
    out = c.update(odom(), reference())
    assert out.thrust_n == pytest.approx(vehicle.mass_kg * gravity, rel=1e-15)
    assert (out.roll_rad, out.pitch_rad, out.yaw_rad, out.yaw_rate_rad_s) == (0.0, 0.0, 0.0, 0.0)
    assert c.force == (0.0, 0.0, gravity)


def test_the_thrust_is_projected_on_the_current_body_z_axis(position_params, vehicle, gravity):
    # At the reference but rolled by 0.3 rad: f = g e3, T = m g . R e3 = m g cos(0.3).
    c = position(position_params)
    out = c.update(odom(roll=0.3, yaw=0.4), reference(yaw=0.4))
    assert out.thrust_n == pytest.approx(vehicle.mass_kg * gravity * math.cos(0.3), rel=1e-12)
    assert (out.roll_rad, out.pitch_rad) == pytest.approx((0.0, 0.0), abs=1e-15)


def test_the_specific_force_is_the_equation(position_params, vehicle, gravity):
    """f = a_d + g e3 - (K_x e + K_v e') / m, per axis, with the RotorS gains."""
    c = position(position_params)
    p, p_ref, v, v_ref = (0.1, -0.2, 1.9), (0.3, 0.1, 2.0), (0.2, -0.1, 0.05), (0.5, 0.0, 0.1)
    a_ref = (0.3, -0.2, 0.1)
    c.update(odom(p=p, v_body=v), reference(p=p_ref, v=v_ref, a=a_ref))
    m = vehicle.mass_kg
    kx, kv = ROTORS_HUMMINGBIRD['lee.position_gain'], ROTORS_HUMMINGBIRD['lee.velocity_gain']
    expected = [a_ref[k] - (kx[k] * (p[k] - p_ref[k]) + kv[k] * (v[k] - v_ref[k])) / m
                + (gravity if k == 2 else 0.0) for k in range(3)]
    np.testing.assert_allclose(c.force, expected, rtol=1e-14, atol=1e-15)
    assert c.internals()['kp_x'] == pytest.approx(4.0 / m) and c.internals()['kd_z'] == pytest.approx(2.2 / m)


@pytest.mark.parametrize('yaw_ref', [0.0, 0.7, -2.5])
def test_a_lateral_error_tilts_towards_the_reference(position_params, vehicle, gravity, yaw_ref):
    """Reference 1 m to +x, then to +y: the desired body z axis leans that way (ENU world,
    FLU body) and is exactly along f; at yaw 0, +x is a positive pitch and +y a negative roll."""
    m, k = vehicle.mass_kg, ROTORS_HUMMINGBIRD['lee.position_gain'][0]
    for direction in ((1.0, 0.0), (0.0, 1.0)):
        c = position(position_params)
        target = (direction[0], direction[1], 2.0)
        out = c.update(odom(yaw=yaw_ref), reference(p=target, yaw=yaw_ref))
        b3 = np.array(matrix_from_euler_zyx(out.roll_rad, out.pitch_rad, out.yaw_rad))[:, 2]
        f = np.array([direction[0] * k / m, direction[1] * k / m, gravity])
        np.testing.assert_allclose(b3, f / np.linalg.norm(f), atol=1e-12)
        assert np.dot(b3[:2], direction) > 0.3
        if yaw_ref == 0.0 and direction == (1.0, 0.0):
            assert out.pitch_rad == pytest.approx(math.atan2(k / m, gravity), rel=1e-12)
            assert out.roll_rad == pytest.approx(0.0, abs=1e-15)
        if yaw_ref == 0.0 and direction == (0.0, 1.0):
            assert out.roll_rad == pytest.approx(-math.atan2(k / m, gravity), rel=1e-12)
            assert out.pitch_rad == pytest.approx(0.0, abs=1e-15)


def test_the_heading_of_r_des_follows_the_yaw_reference(position_params):
    c = position(position_params)
    out = c.update(odom(yaw=0.2), reference(yaw=1.1))
    assert out.yaw_rad == pytest.approx(1.1, abs=1e-15)
    # Tilted off the heading's axes: b2 is normal to b1_c, b1 leans from b1_c towards b3.
    r = np.array(desired_rotation((1.0, 2.0, 9.0), 0.5))
    b1_c = np.array([math.cos(0.5), math.sin(0.5), 0.0])
    assert np.dot(r[:, 1], b1_c) == pytest.approx(0.0, abs=1e-15)
    assert np.dot(r[:, 0], b1_c) > 0.95
    assert euler_zyx_of_matrix(r.tolist())[2] != pytest.approx(0.5, abs=1e-6)


def test_the_yaw_rate_sent_is_the_references(position_params):
    c = position(position_params)
    out = c.update(odom(yaw=0.0), reference(yaw=0.5, yaw_rate=0.3))
    assert out.yaw_rate_rad_s == 0.3


def test_the_tilt_limit_clips_the_desired_angles(position_params):
    c = position(position_params)
    out = c.update(odom(), reference(p=(10.0, 0.0, 2.0)))
    assert out.pitch_rad == c.loop.max_tilt_rad
    assert c.applied[0] < c.commanded[0]


def test_on_the_ground_with_a_ground_reference_it_idles(position_params):
    c = position(position_params)
    out = c.update(odom(p=(0.0, 0.0, 0.06)), reference(p=(0.0, 0.0, 0.0)))
    assert out.thrust_n == 0.0 and c.idle


# -- the cut between the stages ----------------------------------------------------------
def test_euler_round_trip_of_r_des_is_exact_for_random_attitudes():
    rng = np.random.default_rng(27)
    worst = 0.0
    for _ in range(2000):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r = rotation_matrix(*q)
        if abs(r[2, 0]) > math.sin(math.radians(89.0)):
            continue   # within 1 deg of pitch +-90 deg roll and yaw become one
        back = np.array(matrix_from_euler_zyx(*euler_zyx_of_matrix(r.tolist())))
        worst = max(worst, np.max(np.abs(back - r)))
        # R_des itself, for any specific force with an upward component and any heading.
        f = rng.normal(size=3) + np.array([0.0, 0.0, 3.0])
        if f[2] <= 0.2 * np.linalg.norm(f):
            continue
        rd = np.array(desired_rotation(tuple(f), rng.uniform(-math.pi, math.pi)))
        np.testing.assert_allclose(rd @ rd.T, np.eye(3), atol=1e-14)
        back = np.array(matrix_from_euler_zyx(*euler_zyx_of_matrix(rd.tolist())))
        worst = max(worst, np.max(np.abs(back - rd)))
    assert worst < 1e-12


def test_the_attitude_stage_rebuilds_the_position_stages_r_des(position_params):
    c = position(position_params)
    out = c.update(odom(p=(0.3, -0.4, 1.8), yaw=0.3, v_body=(0.1, 0.2, -0.1)),
                   reference(p=(1.0, 0.5, 2.0), yaw=0.9))
    rebuilt = np.array(matrix_from_euler_zyx(out.roll_rad, out.pitch_rad, out.yaw_rad))
    np.testing.assert_allclose(rebuilt, desired_rotation(c.force, 0.9), atol=1e-14)


# -- the attitude stage ----------------------------------------------------------------------
def _expected_torque(roll, pitch, yaw, rates, cmd):
    """The equations with numpy matrices: tau = J a, a = -(K_R/J) e_R - (K_w/J) e_w."""
    r = rotation_matrix(*quaternion_from_euler_zyx(roll, pitch, yaw))
    rd = np.array(matrix_from_euler_zyx(cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad))
    skew = 0.5 * (rd.T @ r - r.T @ rd)
    e_r = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    e_w = np.array(rates) - r.T @ rd @ np.array([0.0, 0.0, cmd.yaw_rate_rad_s])
    return (-np.array(ROTORS_HUMMINGBIRD['lee.attitude_gain']) * e_r
            - np.array(ROTORS_HUMMINGBIRD['lee.angular_rate_gain']) * e_w)


def test_hover_level_gives_zero_torque_and_equal_rotor_speeds(attitude_params, vehicle, gravity):
    c = attitude(attitude_params)
    weight = vehicle.mass_kg * gravity
    speeds = c.update(odom(yaw=0.4), command(yaw=0.4, thrust=weight)).rotor_speed_rad_s
    assert c.torque_n_m == pytest.approx(ZERO, abs=1e-15)
    hover = math.sqrt(weight / (4 * vehicle.uniform('rotor_thrust_coefficients_n_s2')))
    assert speeds == pytest.approx((hover,) * 4, rel=1e-12)


@pytest.mark.parametrize('yaw, yaw_des', [(0.0, 0.3), (0.5, 0.2), (2.0, -2.0)])
def test_a_pure_yaw_error_gives_a_pure_z_torque_of_the_equation(attitude_params, vehicle, gravity,
                                                                 yaw, yaw_des):
    """R = Rz(psi), R_d = Rz(psi_d): e_R = (0, 0, sin(psi - psi_d)), tau_z = -K_R,z e_R,z:
    towards the desired heading (the short way round)."""
    c = attitude(attitude_params)
    c.update(odom(yaw=yaw), command(yaw=yaw_des, thrust=vehicle.mass_kg * gravity))
    tx, ty, tz = c.torque_n_m
    assert (tx, ty) == pytest.approx((0.0, 0.0), abs=1e-15)
    assert tz == pytest.approx(-0.035 * math.sin(yaw - yaw_des), rel=1e-12)
    assert math.copysign(1.0, tz) == math.copysign(1.0, math.sin(yaw_des - yaw))
    assert c.error_rotation[2] == pytest.approx(math.sin(yaw - yaw_des), rel=1e-12)


@pytest.mark.parametrize('axis, angle', [(0, 0.2), (0, -0.35), (1, 0.25), (1, -0.1)])
def test_a_tilt_gives_the_restoring_torque_of_the_equation(attitude_params, vehicle, gravity,
                                                           axis, angle):
    """Rolled (pitched) by phi with a level command: e_R = sin(phi) on that axis, so the
    torque is -K_R sin(phi), back towards level; a body rate adds -K_w w."""
    c = attitude(attitude_params)
    tilt = {'roll': angle} if axis == 0 else {'pitch': angle}
    c.update(odom(**tilt), command(thrust=vehicle.mass_kg * gravity))
    expected = [0.0, 0.0, 0.0]
    expected[axis] = -0.7 * math.sin(angle)
    assert c.torque_n_m == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert c.torque_n_m[axis] * angle < 0.0
    rates = [0.0, 0.0, 0.0]
    rates[axis] = 0.5
    c.update(odom(rates=tuple(rates), **tilt), command(thrust=vehicle.mass_kg * gravity))
    expected[axis] -= 0.1 * 0.5
    assert c.torque_n_m == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_the_torque_is_the_equation_on_random_states(attitude_params):
    c = attitude(attitude_params)
    rng = np.random.default_rng(7)
    for _ in range(200):
        roll, pitch, yaw = rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), rng.uniform(-3, 3)
        rates = tuple(rng.uniform(-2, 2, size=3))
        cmd = command(*rng.uniform(-0.5, 0.5, size=2), rng.uniform(-3, 3), 7.0,
                      rng.uniform(-1, 1))
        c.update(odom(roll=roll, pitch=pitch, yaw=yaw, rates=rates), cmd)
        np.testing.assert_allclose(c.torque_n_m, _expected_torque(roll, pitch, yaw, rates, cmd),
                                   rtol=1e-12, atol=1e-15)


def test_the_rotor_speeds_realise_the_torque_through_the_mixer(attitude_params, vehicle, gravity):
    c = attitude(attitude_params)
    speeds = c.update(odom(roll=0.05, yaw=0.1, rates=(0.1, -0.2, 0.1)),
                      command(pitch=0.05, yaw=0.2, thrust=vehicle.mass_kg * gravity,
                              yaw_rate=0.2)).rotor_speed_rad_s
    # What the rotors give (docs/control.md's allocation, from the vehicle's geometry).
    thrusts = vehicle.uniform('rotor_thrust_coefficients_n_s2') * np.square(speeds)
    x, y = vehicle.rotor_positions_m()[:, 0], vehicle.rotor_positions_m()[:, 1]
    spin = np.asarray(vehicle.rotor_directions, dtype=float)
    given = [thrusts.sum(), y @ thrusts, -x @ thrusts, -vehicle.uniform('rotor_moment_constants_m') * spin @ thrusts]
    np.testing.assert_allclose(given, [vehicle.mass_kg * gravity, *c.torque_n_m], rtol=1e-9,
                               atol=1e-12)


def test_the_attitude_controller_interface(attitude_params, vehicle):
    c = make_attitude_controller({**attitude_params, 'controller_type': 'lee'}, WHERE)
    assert isinstance(c, LeeAttitudeController) and c.name == 'lee' and c.integral == []
    assert set(c.command_fields) <= {'roll_rad', 'pitch_rad', 'yaw_rad', 'thrust_n', 'yaw_rate_rad_s'}
    first = c.update(odom(roll=0.1), command(thrust=6.0))
    assert set(c.internals()) == set(c.internal_names)
    assert all(isinstance(v, float) for v in c.internals().values())
    assert c.hold_command(20 * MS).rotor_speed_rad_s == first.rotor_speed_rad_s
    c.reset()
    assert c.update(odom(), command(thrust=0.0)).rotor_speed_rad_s == (0.0,) * 4
    equal = math.sqrt(3.0 / (4 * vehicle.uniform('rotor_thrust_coefficients_n_s2')))
    assert c.rotor_speeds_rad_s(3.0) == pytest.approx((equal,) * 4, rel=1e-12)


# -- in the loop -------------------------------------------------------------------------------
SQUARE_MAX_ERROR_M, SQUARE_MAX_ISE = 0.5, 1.0     # docs/control.md's bounds


def test_lee_flies_the_square_over_its_own_attitude_stage():
    result = simulate(RunSpec(controller='lee', record=True))
    assert result.names['attitude_controller'] == 'lee'
    assert result.rejected_inputs == 0 and result.end_reason is None
    assert max(result.metrics.max_abs_error_m) < SQUARE_MAX_ERROR_M
    assert result.metrics.ise < SQUARE_MAX_ISE
    s = result.series
    for t, corner in ((24.9, (2, 2, 2)), (39.9, (0, 0, 2)), (49.99, (0, 0, 0.06))):
        i = int(round(t * 100))
        np.testing.assert_allclose([s['x_m'][i], s['y_m'][i], s['z_m'][i]], corner, atol=0.1)


@pytest.mark.parametrize('attitude_controller', ['pid', 'lee'])
def test_a_swap_fipd_lee_fipd_is_bumpless_and_tracks_the_square(attitude_controller):
    """FiPD -> lee at t = 18 s (the square accelerates the vehicle there) and back at 33 s.
    Over the default inner loop the thrust moves by less than docs/control.md's 0.05 N per
    step and the desired angles by less than 0.025 rad (FiPD's own flight steps them by up
    to 0.019 rad around these times); over lee's attitude stage, under which FiPD's own
    flight steps the thrust by up to 0.074 N and the angles by 0.028 rad, by less than
    0.08 N and 0.04 rad. Measured: 0.024 N, 0.014 rad; 0.054 N, 0.034 rad (FiPD brings its
    PD term back in over its estimator's 0.1 s). Without the transfers FiPD -> lee stepped
    the thrust by 0.13 N (0.75 N over lee's stage) and lee -> FiPD the roll by 0.27 rad."""
    swaps = (18.0, 33.0)
    thrust_bound, angle_bound = (0.05, 0.025) if attitude_controller == 'pid' else (0.08, 0.04)
    result = simulate(RunSpec(controller='fipd', record=True,
                              switches=((swaps[0], 'lee'), (swaps[1], 'fipd')),
                              overrides={'attitude_controller': {'controller_type': attitude_controller}}))
    alone = simulate(RunSpec(controller='fipd', record=True, overrides={
        'attitude_controller': {'controller_type': attitude_controller}})).series
    s = result.series
    for t in swaps:
        i = int(round(t * 100))
        assert s['t_s'][i] == pytest.approx(t)
        window = slice(i - 1, i + 300)
        for name in ('thrust_n', 'roll_des_rad', 'pitch_des_rad'):
            steps = np.abs(np.diff(s[name]))[window]
            bound = thrust_bound if name == 'thrust_n' else angle_bound
            assert steps.max() < bound, (t, name, i - 1 + int(steps.argmax()), steps.max())
    # lee flew in between, and the square was tracked.
    between = slice(int(round(swaps[0] * 100)) + 100, int(round(swaps[1] * 100)))
    assert np.max(np.abs(s['thrust_n'][between] - alone['thrust_n'][between])) > 0.01
    assert result.rejected_inputs == 0 and result.end_reason is None
    assert max(result.metrics.max_abs_error_m) < SQUARE_MAX_ERROR_M
    assert result.metrics.ise < SQUARE_MAX_ISE


def test_a_swap_from_the_ground_does_not_fade_anything(position_params):
    """On the ground the previous controller idled: lee starts with its own law."""
    fipd = make_position_controller({**position_params, 'controller_type': 'fipd'}, WHERE)
    fipd.update(odom(p=(0.0, 0.0, 0.06)), reference(p=(0.0, 0.0, 0.0)))
    c = position(position_params)
    c.start_from(fipd)
    c.update(odom(stamp_ns=20 * MS, p=(0.0, 0.0, 0.5)), reference(p=(0.0, 0.0, 1.0)))
    assert c.transfer == [0.0, 0.0, 0.0]


def test_lee_comes_back_from_an_odometry_outage_without_a_jump():
    """No odometry for the position controller from 10 to 11.5 s of a hover: its failsafe
    descends 0.35 m, then lee resumes from the failsafe's last command and the transfer
    fades the 3.3 N gap to the law's climb: at most 0.066 N per step here, where FiPD's
    steady restart steps the thrust by 1.7 N at once and iPD's by 1.0 N."""
    hover_only = {'trajectories.soak.times_s': [2.0, 100.0, 105.0, 110.0, 115.0],
                  'trajectories.soak.repeat_from_s': 100.0}
    result = simulate(RunSpec(controller='lee', trajectory='soak', duration_s=19.0, record=True,
                              odometry_outages=((10.0, 11.5),),
                              overrides={'trajectory_generator': hover_only}))
    s = result.series
    t, on = s['t_s'], s['failsafe'] == 1.0
    assert t[on][0] == pytest.approx(10.5) and t[on][-1] == pytest.approx(11.49)
    back = int(np.argmax(t >= 11.5))
    steps = np.abs(np.diff(s['thrust_n'][back - 1:back + 300]))
    assert steps[:2].max() == 0.0 and steps.max() < 0.1, steps.max()
    assert abs(s['z_m'][-1] - 1.0) < 0.01 and result.end_reason is None


@pytest.mark.dds
def test_lee_flies_the_graph_as_in_the_engine(ros_domain, tmp_path):
    from graph_helpers import run_graph
    report = run_graph(tmp_path / 'run', '--controller', 'lee', '--duration', '12')
    engine = simulate(RunSpec(controller='lee', duration_s=12.0)).summary()
    assert (report['ise'], report['isci']) == (engine.ise, engine.isci)
    assert report['controller'] == 'lee' and report['attitude_controller'] == 'lee'


def test_the_table_gives_lee_a_column_beside_the_papers_controllers():
    from fmfc_ros.reproduction.table import table5_markdown
    results = [{'trajectory': 'square', 'scenario': 'nominal', 'controller': c, 'ise': ise,
                'isci': 1800.0} for c, ise in (('lee', 0.1173), ('fipd', 0.0672))]
    header, _, ise, _ = table5_markdown(results).splitlines()
    assert header == '| scenario | metric | FiPD | lee |'
    assert ise.startswith('| nominal | ISE | 0.0672 (') and ise.endswith('| 0.1173 |')
