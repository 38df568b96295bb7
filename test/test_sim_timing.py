"""The simulator's timing statistics (sim_node/timing.py): the same figures as sorting
every sample, in memory that does not grow with the run."""
import random

import pytest

from sim_node.timing import Histogram, PeriodJitter, StepTimes

MS = 1_000_000


def test_quantiles_match_the_sorted_samples_to_the_resolution():
    rng = random.Random(3)
    values = [int(rng.expovariate(1 / (2 * MS))) for _ in range(20_000)]
    h = Histogram()
    for v in values:
        h.add(v)
    ordered = sorted(values)
    for f in (0.0, 0.5, 0.9, 0.99, 1.0):
        exact = ordered[min(len(ordered) - 1, int(f * len(ordered)))]
        assert exact - h.resolution_ns < h.quantile_ns(f) <= exact
    assert h.max_ns == ordered[-1]
    assert h.mean_ns() == pytest.approx(sum(values) / len(values))


def test_memory_is_bounded_by_the_bins_not_the_samples():
    h = Histogram()
    for i in range(200_000):
        h.add((i % 500) * 10_000 + 3)    # 500 distinct 10 us bins
    assert h.count == 200_000 and h.distinct_bins == 500


def test_values_beyond_the_range_share_the_last_bin_but_the_max_is_exact():
    h = Histogram(resolution_ns=10, range_ns=100)
    for v in (5, 50, 10_000):
        h.add(v)
    assert h.quantile_ns(1.0) == 100 and h.max_ns == 10_000


def test_an_empty_histogram_has_no_quantile():
    with pytest.raises(ValueError, match='no samples'):
        Histogram().quantile_ns(0.5)


def test_real_time_summary_reports_period_jitter_and_exact_command_delays():
    jitter = PeriodJitter(10 * MS)
    for k, late in enumerate([0, 0, 2, 0, 0]):
        jitter.step_started(k * 10 * MS + late * MS)
        jitter.command_arrived(k * 10 * MS + 3 * MS)
    for delay_ms in (3, 3, 4, 12):
        jitter.command_applied(delay_ms * MS)
    s = jitter.summary()
    assert s['step_period_ms_median'] == 10.0
    assert s['step_jitter_ms_max'] == 2.0
    assert s['command_jitter_ms_max'] == 0.0
    assert (s['command_delay_ms_median'], s['command_delay_ms_max']) == (4.0, 12.0)


def test_lockstep_summary_leaves_out_the_first_step():
    times = StepTimes()
    times.record(0, 50 * MS, 900 * MS)            # start-up: not counted
    for k in range(1, 5):
        times.record(k * 2 * MS, MS // 2, MS)
    s = times.summary()
    assert s['round_trip_ms_max'] == 1.0 and s['publish_ms_median'] == 0.5
    assert s['step_ms_mean'] == 2.0
