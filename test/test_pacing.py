"""Real-time pacing (sim_node/pacing.py) and the engine's command delay, which measures
what the real-time graph's latency does to the loop."""
import math

import pytest

from fmfc_ros.graph.run_spec import RunSpec

from fmfc_ros.engine.flight import CommandDelayError, Engine
from sim_node.pacing import WallClockPacer

MS = 1_000_000


def test_sim_now_is_the_last_whole_physics_instant_the_wall_clock_reached():
    pacer = WallClockPacer(100.0, 1.0, resolution_ns=MS, max_lag_ns=10 * MS)
    assert pacer.sim_now_ns(99.0) == 0                      # before the start
    assert pacer.sim_now_ns(100.0) == 0
    assert pacer.sim_now_ns(100.0123) == 12 * MS            # floored, never ahead
    assert pacer.deadline_s(12 * MS) == pytest.approx(100.012)


def test_real_time_factor_scales_sim_time_per_wall_second():
    pacer = WallClockPacer(0.0, 2.0, resolution_ns=MS, max_lag_ns=10 * MS)
    assert pacer.sim_now_ns(1.0) == 2000 * MS
    assert pacer.deadline_s(1000 * MS) == pytest.approx(0.5)


def test_a_small_lag_is_caught_up_a_large_one_slips_the_sim_clock():
    pacer = WallClockPacer(0.0, 1.0, resolution_ns=MS, max_lag_ns=10 * MS)
    assert pacer.slip_if_late(20 * MS, 0.025) == 0          # 5 ms late: caught up
    assert pacer.deadline_s(20 * MS) == pytest.approx(0.020)
    given_up = pacer.slip_if_late(20 * MS, 0.070)           # 50 ms late: slipped
    assert given_up == 50 * MS
    assert pacer.deadline_s(20 * MS) == pytest.approx(0.070)  # due now
    assert pacer.sim_now_ns(0.080) == 30 * MS               # paced from there on
    assert (pacer.slips, pacer.slipped_ns) == (1, 50 * MS)


@pytest.mark.parametrize('kwargs', [dict(real_time_factor=0.0), dict(real_time_factor=math.nan),
                                    dict(resolution_ns=0), dict(max_lag_ns=-1)])
def test_bad_pacing_arguments_are_refused(kwargs):
    args = dict(start_wall_s=0.0, real_time_factor=1.0, resolution_ns=MS, max_lag_ns=0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        WallClockPacer(**args)


def _advance_calls(delay_s, commands):
    """The integration calls the engine's plant loop makes for these successive rotor
    commands, each given at the start of its control period as the engine gives them."""
    engine = Engine(RunSpec(trajectory='hover', command_delay_s=delay_s))
    plant = engine.plant
    calls = []
    real_advance = plant.plant.advance

    def advance(speeds, duration_ns):
        calls.append((tuple(speeds), duration_ns))
        real_advance(speeds, duration_ns)
    plant.plant.advance = advance
    for speeds in commands:
        plant.command(speeds, plant.stamp_ns + engine.command_delay_ns)
        plant.advance_period()
    return calls


def test_without_delay_each_command_is_held_for_its_whole_period():
    a, b = (100.0,) * 4, (200.0,) * 4
    assert _advance_calls(0.0, [a, b]) == [(a, 10 * MS), (b, 10 * MS)]


def test_a_delayed_command_takes_over_that_long_into_the_period():
    a, b = (100.0,) * 4, (200.0,) * 4
    stopped = (0.0,) * 4
    assert _advance_calls(0.003, [a, b]) == [(stopped, 3 * MS), (a, 7 * MS), (a, 3 * MS), (b, 7 * MS)]
    # Longer than a period: two steps behind.
    assert _advance_calls(0.02, [a, b, a]) == [(stopped, 10 * MS), (stopped, 10 * MS), (a, 10 * MS)]


@pytest.mark.parametrize('delay_s', [-0.001, 0.0015, math.nan, math.inf, 11.0])
def test_bad_command_delays_are_refused_naming_the_field(delay_s):
    with pytest.raises(CommandDelayError, match='command_delay_s'):
        Engine(RunSpec(command_delay_s=delay_s))
