"""Closed-loop behaviour of the control core in the in-process engine."""
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fmfc_ros.control.factory import make_position_controller
from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.flight import Engine, simulate
from fmfc_ros.model.samples import OdometrySample
from fmfc_ros.model.trajectories import load_trajectory

CONTROLLERS = ('fipd', 'ipd', 'fuzzy_pid')

# Documented bounds for the nominal square (docs/control.md): every controller stays
# within 0.5 m of the reference on every axis and below ISE 1.0 m^2 s.
SQUARE_MAX_ERROR_M = 0.5
SQUARE_MAX_ISE = 1.0


def waypoint_overrides(times, positions, yaws, duration, transition=2.0, start=(0.0, 0.0, 1.0)):
    return {'trajectory_generator': {
        'trajectory': 'square',
        'trajectories.square.start_position_m': list(start),
        'trajectories.square.times_s': list(times),
        'trajectories.square.positions_m': [c for p in positions for c in p],
        'trajectories.square.yaws_rad': list(yaws),
        'trajectories.square.transition_s': transition,
        'trajectories.square.duration_s': duration},
        'sim_node': {'initial_position_m': list(start)}}


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_each_controller_flies_the_nominal_square_within_the_documented_bound(controller):
    result = simulate(RunSpec(controller=controller, record=True))
    s = result.series
    assert result.rejected_inputs == 0
    assert result.metrics.samples == 5000
    assert max(result.metrics.max_abs_error_m) < SQUARE_MAX_ERROR_M
    assert result.metrics.ise < SQUARE_MAX_ISE
    # It really flew the square: it holds (2, 2, 2) from 20 to 25 s and (0, 0, 2) from 35 to
    # 40 s, and ends landed.
    for t, corner in ((9.9, (0, 0, 2)), (24.9, (2, 2, 2)), (39.9, (0, 0, 2)), (49.99, (0, 0, 0.06))):
        i = int(round(t * 100))
        np.testing.assert_allclose([s['x_m'][i], s['y_m'][i], s['z_m'][i]], corner, atol=0.1)
    assert np.all(np.isfinite(np.column_stack([s[f'rotor_{i}_rad_s'] for i in range(4)])))


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_positive_x_step_moves_the_vehicle_towards_plus_x(controller):
    # Started in the air with the rotors stopped: the minimum airborne thrust catches the
    # fall at once; iPD's estimator takes ~10 s to settle its 30 % overshoot of the 1 m leg.
    spec = RunSpec(controller=controller, record=True,
                   overrides=waypoint_overrides([2.0], [(1.0, 0.0, 1.0)], [0.0], 12.0))
    s = simulate(spec).series
    pitch_at_start = s['pitch_des_rad'][205]
    assert pitch_at_start > 0.0  # positive pitch tilts the thrust towards +x (FLU, ENU)
    assert s['x_m'][-1] == pytest.approx(1.0, abs=0.05)
    assert np.min(s['x_m']) > -0.01


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_positive_yaw_step_turns_the_vehicle_counter_clockwise(controller):
    spec = RunSpec(controller=controller, record=True,
                   overrides=waypoint_overrides([2.0], [(0.0, 0.0, 1.0)], [0.5], 8.0))
    s = simulate(spec).series
    assert s['yaw_rad'][-1] == pytest.approx(0.5, abs=0.02)
    assert np.min(s['yaw_rad']) > -0.01
    assert np.max(np.abs(s['x_m'])) < 0.02 and np.max(np.abs(s['y_m'])) < 0.02


def test_impossible_reference_saturates_cleanly_and_recovers():
    # 100 m up in 1 s, then back to 1 m: thrust saturates, nothing diverges.
    overrides = waypoint_overrides([2.0, 3.0], [(0.0, 0.0, 100.0), (0.0, 0.0, 1.0)],
                                   [0.0, 0.0], 40.0, transition=1.0)
    # The default geofence ends a run at 30 m; this one is about saturation, so fence high.
    overrides['sim_node'] = {'safety.geofence_max_m': [30.0, 30.0, 200.0]}
    spec = RunSpec(controller='fipd', record=True, overrides=overrides)
    result = simulate(spec)
    assert result.end_reason is None
    s = result.series
    params = node_parameters(spec)['position_controller']
    controller = make_position_controller(params, 'test')
    max_thrust = controller.loop.max_thrust_n
    assert np.max(s['thrust_n']) == pytest.approx(max_thrust)
    assert np.all(s['thrust_n'] <= max_thrust) and np.all(s['thrust_n'] >= 0.0)
    rotors = np.column_stack([s[f'rotor_{i}_rad_s'] for i in range(4)])
    assert np.all(np.isfinite(rotors)) and np.all(rotors <= 838.0)
    assert np.all(np.abs(s['roll_des_rad']) <= controller.loop.max_tilt_rad + 1e-12)
    assert s['z_m'][-1] == pytest.approx(1.0, abs=0.05)


def test_nan_in_odometry_is_rejected_with_a_clear_error_and_a_safe_command():
    params = node_parameters(RunSpec())['position_controller']
    controller = make_position_controller(params, 'test')
    ref = load_trajectory('hover').sample(0)
    good = OdometrySample(0, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    first = controller.update(good, ref)
    bad = OdometrySample(10_000_000, (0.0, math.nan, 1.0), (1.0, 0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError, match='odometry position contains a non-finite value'):
        controller.update(bad, ref)
    zero_quat = OdometrySample(10_000_000, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0),
                               (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError, match='norm 0, not 1'):
        controller.update(zero_quat, ref)
    safe = controller.safe_command(10_000_000)
    assert (safe.roll_rad, safe.pitch_rad) == (0.0, 0.0)
    assert safe.thrust_n == first.thrust_n and math.isfinite(safe.thrust_n)
    # The refused samples left no trace: the next good sample is accepted.
    assert math.isfinite(controller.update(replace(good, stamp_ns=10_000_000), ref).thrust_n)


def test_engine_turns_rejected_odometry_into_safe_commands_and_keeps_flying():
    engine = Engine(RunSpec(controller='ipd', trajectory='hover', duration_s=6.0, record=True,
                            overrides={'sim_node': {'initial_position_m': [0.0, 0.0, 1.0]}}))
    measure = engine.plant.sensor.measure

    def flaky(truth):
        odom = measure(truth)
        if 300 <= truth.stamp_ns // 10_000_000 < 303:
            return OdometrySample(odom.stamp_ns, (math.inf, 0.0, 1.0), odom.orientation_wxyz,
                                  odom.linear_velocity_body_m_s, odom.angular_velocity_body_rad_s)
        return odom
    engine.plant.sensor.measure = flaky
    result = engine.run()
    assert result.rejected_inputs == 3
    assert abs(result.series['z_m'][-1] - 1.0) < 0.01
    assert np.all(np.isfinite(result.series['thrust_n']))


def test_two_engine_runs_give_bit_identical_time_series():
    spec = RunSpec(controller='fipd', scenario='wind', duration_s=20.0, record=True,
                   overrides={'sim_node': {'odometry_noise.enabled': True, 'odometry_noise.seed': 5}})
    a, b = simulate(spec), simulate(spec)
    assert a.series.keys() == b.series.keys()
    for name in a.series:
        assert np.array_equal(a.series[name], b.series[name]), name
    assert a.metrics == b.metrics


def test_switching_fipd_to_ipd_mid_flight_does_not_jump_the_thrust():
    spec = RunSpec(controller='fipd', duration_s=30.0, record=True, switches=((20.0, 'ipd'),))
    result = simulate(spec)
    thrust = result.series['thrust_n']
    i = 2000
    assert result.series['t_s'][i] == 20.0
    jump = abs(thrust[i] - thrust[i - 1])
    # docs/control.md: the transfer is bumpless to within 0.05 N.
    assert jump < 0.05, jump
    assert max(result.metrics.max_abs_error_m) < SQUARE_MAX_ERROR_M


@pytest.mark.parametrize('previous, successor', [('fipd', 'ipd'), ('ipd', 'fipd')])
@pytest.mark.parametrize('swap_s', [17.9, 18.0, 18.02])
def test_swapping_model_free_controllers_while_accelerating_does_not_jump_the_thrust(
        previous, successor, swap_s):
    """At t = 18 s the square accelerates the vehicle: a swap that restarted the estimate
    of F as if it did not (the steady assumption) stepped the thrust by up to 0.095 N per
    step in the steps after the swap (CI, graph swap test); the successor takes over the
    estimate."""
    result = simulate(RunSpec(controller=previous, duration_s=22.0, record=True,
                              switches=((swap_s, successor),)))
    swap = int(round(swap_s * 100))
    assert result.series['t_s'][swap] == pytest.approx(swap_s)
    steps = np.abs(np.diff(result.series['thrust_n'][swap - 1:swap + 300]))
    assert steps.max() < 0.05, (swap + int(steps.argmax()), steps.max())


@pytest.mark.parametrize('swap_s', [18.0, 33.0])
def test_swapping_fuzzy_pid_for_fipd_does_not_jump_the_commands(swap_s):
    """From a controller of another kind FiPD's estimate of F starts where its first input
    is the one applied, and its filter brings the PD term in: restarted as if steady, the
    PD term on the Fuzzy PID's errors came in at once (0.057-0.064 N of thrust and
    0.27 rad of roll in one step at these times); measured now 0.025 N and 0.013 rad."""
    result = simulate(RunSpec(controller='fuzzy_pid', duration_s=swap_s + 4.0, record=True,
                              switches=((swap_s, 'fipd'),)))
    swap = int(round(swap_s * 100))
    s = result.series
    assert s['t_s'][swap] == pytest.approx(swap_s)
    assert np.abs(np.diff(s['thrust_n'][swap - 1:swap + 300])).max() < 0.05
    for angle in ('roll_des_rad', 'pitch_des_rad'):
        assert np.abs(np.diff(s[angle][swap - 1:swap + 300])).max() < 0.025, angle


@pytest.mark.parametrize('scenario', ['nominal', 'parameter_uncertainty', 'payload', 'wind'])
@pytest.mark.parametrize('controller', CONTROLLERS)
def test_every_controller_flies_the_aggressive_trajectory_in_every_scenario(controller, scenario):
    result = simulate(RunSpec(controller=controller, trajectory='aggressive', scenario=scenario))
    assert result.rejected_inputs == 0
    assert max(result.metrics.max_abs_error_m) < SQUARE_MAX_ERROR_M
    assert math.isfinite(result.metrics.ise) and math.isfinite(result.metrics.isci)


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_taking_off_towards_a_far_set_point_does_not_flip(controller):
    """A set point 2 m away and 0.94 m up, from rest on the ground (a user's first
    reference with --trajectory external): FiPD's hard climb used to overshoot into a zero
    thrust command, leaving the rotors no torque to hold the attitude; the minimum
    airborne thrust and the torque-keeping mixer fly it."""
    from fmfc_ros.model.samples import ReferenceSample
    engine = Engine(RunSpec(controller=controller, trajectory='hover', duration_s=12.0,
                            record=True))

    class FarPoint:
        duration_s = 12.0

        def sample(self, stamp_ns):
            zero = (0.0, 0.0, 0.0)
            return ReferenceSample(stamp_ns, (2.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), zero, zero,
                                   zero, zero)
    engine.trajectory = FarPoint()
    result = engine.run()
    s = result.series
    assert result.end_reason is None
    assert np.max(np.abs(s['pitch_rad'])) < 0.8
    np.testing.assert_allclose([s['x_m'][-1], s['z_m'][-1]], [2.0, 1.0], atol=0.05)


@pytest.mark.parametrize('controller_type', ['fipd', 'ipd', 'fuzzy_pid'])
def test_inputs_inside_the_limits_are_applied_exactly_at_any_heading(controller_type):
    """`applied != commanded` must mean a limit acted, not the rounding of the yaw
    rotation's round trip (docs/control.md: Fuzzy PID's anti-windup decides on it)."""
    params = node_parameters(RunSpec())['position_controller']
    ref = load_trajectory('hover').sample(0)
    offset_m = (0.03, -0.02, 0.01)
    steps, dt_ns = 40, 10_000_000
    for yaw in np.linspace(-3.0, 3.0, 13):
        controller = make_position_controller(params, 'test', controller_type)
        quat = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        position = tuple(p + d for p, d in zip(ref.position_m, offset_m))
        for k in range(steps):
            odom = OdometrySample(k * dt_ns, position, quat, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            command = controller.update(odom, ref)
            assert abs(command.roll_rad) < controller.loop.max_tilt_rad   # nothing clipped
            assert abs(command.pitch_rad) < controller.loop.max_tilt_rad
            assert controller.applied[:2] == controller.commanded[:2], (yaw, k)   # u_x, u_y
        if controller_type == 'fuzzy_pid':
            # The error never changed and no limit acted: every step after the first
            # integrated it.
            for axis, error in enumerate(offset_m):
                assert controller.integral[axis] == pytest.approx(
                    (steps - 1) * error * dt_ns * 1e-9, rel=1e-9), (yaw, axis)


#: glibc picks the FMA builds of sin, cos, exp... on CPUs that have FMA; this hides them.
NO_FMA_LIBM = 'glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable,-FMA4_Usable,-AVX2,-FMA,-FMA4'
ISE_OF_A_RUN = ('from fmfc_ros.graph.run_spec import RunSpec; from fmfc_ros.engine.flight import simulate; '
                "print(repr(simulate(RunSpec(controller='fuzzy_pid')).summary().ise))")


def test_the_fuzzy_pid_square_gives_the_same_ise_with_either_build_of_libm():
    """The last bit of libm's results differs between its FMA and plain builds; a loop that
    amplifies it (as the anti-windup did, deciding on rounding) prints other numbers on
    another machine. On a CPU without FMA both runs take the plain build."""
    repo = str(Path(__file__).resolve().parent.parent)
    runs = {}
    for build, tunables in (('default', None), ('no FMA', NO_FMA_LIBM)):
        env = {k: v for k, v in os.environ.items() if k != 'GLIBC_TUNABLES'}
        env['PYTHONPATH'] = repo
        if tunables:
            env['GLIBC_TUNABLES'] = tunables
        runs[build] = subprocess.run([sys.executable, '-c', ISE_OF_A_RUN], env=env, cwd=repo,
                                     capture_output=True, text=True, check=True,
                                     timeout=300).stdout.strip()
    assert runs['default'] == runs['no FMA'], runs
