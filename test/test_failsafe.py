"""The descent failsafe (fmfc_ros.control.failsafe), on its own: a point mass flown by it
descends at the configured rate, lands and stops; bad numbers never leave it."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmfc_ros.control.failsafe import DescentFailsafe, FailsafeConfig
from fmfc_ros.graph.file import load_graph
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.samples import AttitudeThrustCommand, NS_PER_S
from fmfc_ros.model.vehicle import VehicleParams, World

PERIOD_NS = 10_000_000


def config_for(executable: str, **overrides) -> tuple[FailsafeConfig, VehicleParams, World]:
    params = load_graph().node_by_executable(executable).run_parameters()
    params.update({f'failsafe.{k}': v for k, v in overrides.items()})
    vehicle = VehicleParams.from_params(params, 'test')
    world = World.from_params(params, 'test')
    contact = world.ground_height_m + vehicle.landing_gear_height_m
    config = FailsafeConfig.from_params(params, 'test', world.gravity_m_s2,
                                        vehicle.max_total_thrust_n(), contact)
    return config, vehicle, world


def hovering(config: FailsafeConfig, thrust_n: float, seconds_of_hover: float = 5.0) -> DescentFailsafe:
    failsafe = DescentFailsafe(config)
    for k in range(int(seconds_of_hover * NS_PER_S / PERIOD_NS)):
        failsafe.observe(AttitudeThrustCommand(k * PERIOD_NS, 0.0, 0.0, 0.7, thrust_n))
    return failsafe


def fly_point_mass(failsafe, mass_kg, g, start_height_m, contact_m, seconds, closed_loop):
    """Vertical point mass under the failsafe's thrust; returns (t, z, v) samples."""
    z, v, t_ns = start_height_m, 0.0, 0
    start = 10 * NS_PER_S
    out = []
    for _ in range(int(seconds * NS_PER_S / PERIOD_NS)):
        now = start + t_ns
        cmd = (failsafe.command(now, v, z) if closed_loop else failsafe.command(now))
        a = cmd.thrust_n / mass_kg - g
        if z <= contact_m and a < 0.0:
            z, v, a = contact_m, 0.0, 0.0   # the ground holds it
        v += a * PERIOD_NS / NS_PER_S
        z = max(contact_m, z + v * PERIOD_NS / NS_PER_S)
        t_ns += PERIOD_NS
        out.append((t_ns / NS_PER_S, z, v, cmd))
    return out


def test_hover_estimate_is_the_vertical_component_of_the_commands():
    config, vehicle, world = config_for('attitude_controller')
    failsafe = DescentFailsafe(config)
    for k in range(1000):
        failsafe.observe(AttitudeThrustCommand(k * PERIOD_NS, 0.2, -0.1, 0.3, 8.0))
    assert failsafe.hover_thrust_n == pytest.approx(8.0 * math.cos(0.2) * math.cos(-0.1), rel=1e-6)
    assert failsafe.last_yaw_rad == 0.3


def test_staleness_counts_from_the_last_input_and_never_before_the_first():
    config, _, _ = config_for('position_controller')
    failsafe = DescentFailsafe(config)
    assert not failsafe.is_stale(None, 100 * NS_PER_S)
    assert not failsafe.is_stale(NS_PER_S, NS_PER_S + config.stale_after_ns)
    assert failsafe.is_stale(NS_PER_S, NS_PER_S + config.stale_after_ns + 1)


@pytest.mark.parametrize('mass_error', [0.0, 0.15, -0.15])
def test_closed_loop_descent_reaches_the_rate_lands_and_stops_the_rotors(mass_error):
    config, vehicle, world = config_for('attitude_controller')
    g = world.gravity_m_s2
    # The hover estimate comes from the nominal mass; the real one may differ by 15 %.
    failsafe = hovering(config, vehicle.mass_kg * g)
    contact = config.contact_height_m
    samples = fly_point_mass(failsafe, vehicle.mass_kg * (1 + mass_error), g, 5.0, contact, 20.0,
                             closed_loop=True)
    speeds = [v for t, z, v, _ in samples if 4.0 < t < 6.0]
    assert sum(speeds) / len(speeds) == pytest.approx(-config.descent_rate_m_s, abs=0.05)
    for _, _, _, cmd in samples:
        assert (cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad) == (0.0, 0.0, 0.7)
        assert 0.0 <= cmd.thrust_n <= config.max_thrust_n
    landed = [t for t, z, v, cmd in samples if cmd.thrust_n == 0.0]
    assert landed, 'the rotors never stopped'
    assert samples[-1][1] == contact and failsafe.landed
    # Touch-down at about (5 m - contact) / 0.5 m/s plus the ramp.
    assert landed[0] == pytest.approx((5.0 - contact) / config.descent_rate_m_s + 0.25, abs=1.0)


def test_open_loop_descent_at_the_rate_then_thrust_cut_after_the_expected_touch_down():
    config, vehicle, world = config_for('position_controller')
    g = world.gravity_m_s2
    failsafe = hovering(config, vehicle.mass_kg * g)
    failsafe.engage(10 * NS_PER_S, height_m=2.0)
    samples = fly_point_mass(failsafe, vehicle.mass_kg, g, 2.0, config.contact_height_m, 10.0,
                             closed_loop=False)
    ramp_s = config.descent_rate_m_s / config.descent_accel_m_s2
    cruise = [v for t, z, v, _ in samples if ramp_s + 0.1 < t < 3.0]
    assert max(abs(v + config.descent_rate_m_s) for v in cruise) < 1e-9
    expected = failsafe.expected_landing_s()
    touch = next(t for t, z, v, _ in samples if z == config.contact_height_m)
    assert touch == pytest.approx(expected, abs=0.05)
    cut = next(t for t, z, v, cmd in samples if cmd.thrust_n == 0.0)
    assert cut == pytest.approx(expected + config.landed_margin_s, abs=0.03)  # 3 periods


def test_engaged_on_the_ground_or_before_any_thrust_keeps_the_rotors_stopped():
    config, _, _ = config_for('attitude_controller')
    failsafe = DescentFailsafe(config)
    assert failsafe.command(NS_PER_S, 0.0, 1.0).thrust_n == 0.0
    failsafe = hovering(config, 0.0)
    assert failsafe.command(NS_PER_S, 0.0, 1.0).thrust_n == 0.0


def test_release_and_engage_again_start_a_new_descent():
    config, vehicle, world = config_for('attitude_controller')
    failsafe = hovering(config, 7.0)
    failsafe.engage(NS_PER_S)
    assert failsafe.engaged and failsafe.engagements == 1
    failsafe.release()
    assert not failsafe.engaged
    failsafe.engage(2 * NS_PER_S)
    assert failsafe.engagements == 2
    first = failsafe.command(2 * NS_PER_S)
    # A new ramp: the descent acceleration off the hover thrust, from the start again.
    assert first.thrust_n == pytest.approx(7.0 * (1 - config.descent_accel_m_s2 / config.gravity_m_s2))


@pytest.mark.parametrize('name,value,fragment', [
    ('stale_after_s', 0.0, 'failsafe.stale_after_s'),
    ('descent_rate_m_s', -1.0, 'failsafe.descent_rate_m_s'),
    ('descent_accel_m_s2', 'fast', 'failsafe.descent_accel_m_s2'),
])
def test_bad_failsafe_parameters_are_refused_naming_the_parameter(name, value, fragment):
    with pytest.raises(ParameterError, match=fragment.replace('.', r'\.')):
        config_for('attitude_controller', **{name: value})


ATTITUDE_FAILSAFE = config_for('attitude_controller')[0]
finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(-1e6, 1e6), st.none())


@settings(max_examples=300, deadline=None)
@given(thrusts=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=20),
       angles=st.floats(allow_nan=True, allow_infinity=True),
       velocity=finite_or_not, height=finite_or_not,
       tilt=st.floats(allow_nan=True, allow_infinity=True),
       later_ns=st.integers(0, 10**12))
def test_failsafe_commands_are_finite_level_and_within_limits_whatever_it_is_fed(
        thrusts, angles, velocity, height, tilt, later_ns):
    config = ATTITUDE_FAILSAFE
    failsafe = DescentFailsafe(config)
    for k, thrust in enumerate(thrusts):
        failsafe.observe(AttitudeThrustCommand(k * PERIOD_NS, angles, angles, 0.1, thrust))
    failsafe.engage(NS_PER_S, height)
    for now in (NS_PER_S, NS_PER_S + later_ns):
        cmd = failsafe.command(now, velocity, height, tilt)
        assert math.isfinite(cmd.thrust_n) and 0.0 <= cmd.thrust_n <= config.max_thrust_n
        assert cmd.roll_rad == 0.0 and cmd.pitch_rad == 0.0 and math.isfinite(cmd.yaw_rad)


def test_the_engine_flies_an_odometry_outage_as_the_position_controller_node_does():
    """fmfc simulate --odometry-outage: no odometry for the position controller from 10 to
    11.5 s: its failsafe takes over 0.5 s (failsafe.stale_after_s) after the last sample,
    level, descending at 0.5 m/s; odometry back, the failsafe commands that instant and the
    controller resumes from the next, back to the hover."""
    from fmfc_ros.graph.run_spec import RunSpec
    from fmfc_ros.engine.flight import simulate
    hover_only = {'trajectories.soak.times_s': [2.0, 100.0, 105.0, 110.0, 115.0],
                  'trajectories.soak.repeat_from_s': 100.0}
    result = simulate(RunSpec(trajectory='soak', duration_s=19.0, record=True,
                              odometry_outages=((10.0, 11.5),),
                              overrides={'trajectory_generator': hover_only}))
    s = result.series
    t, on = s['t_s'], s['failsafe'] == 1.0
    assert t[on][0] == pytest.approx(10.5) and t[on][-1] == pytest.approx(11.49)
    descent = (t >= 11.0) & (t < 11.5)
    assert np.all(s['roll_des_rad'][descent] == 0.0) and np.all(s['pitch_des_rad'][descent] == 0.0)
    assert np.mean(s['vz_m_s'][descent]) == pytest.approx(-0.5, abs=0.05)
    back = int(np.argmax(t >= 11.5))
    assert s['thrust_n'][back] == s['thrust_n'][back - 1]        # the failsafe's instant
    assert s['thrust_n'][back + 1] != s['thrust_n'][back]        # the controller's next one
    assert abs(s['z_m'][-1] - 1.0) < 0.01 and result.end_reason is None


@pytest.mark.parametrize('wait', [False, True])
def test_wait_for_reference_holds_the_start_until_a_reference_is_queued(wait):
    """position_controller.wait_for_reference: the node's start handshake is ready only
    once a set point or trajectory has been received (docs/external_reference.md)."""
    from fmfc_ros.loops.position import PositionLoop
    from fmfc_ros.model.samples import ReferenceSample
    params = dict(load_graph().node_by_executable('position_controller').run_parameters(),
                  reference_stream=False, wait_for_reference=wait)
    loop = PositionLoop(params, 'position_controller')
    assert loop.start_ready() is not wait
    zero = (0.0, 0.0, 0.0)
    loop.references([ReferenceSample(0, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), zero, zero, zero, zero)])
    assert loop.start_ready()
