"""The fuzzy gain scheduler (Sec. 4.2): rule tables against the paper, the worked example,
the exact fast path against two skfuzzy references, saturation, scaling and validation.

skfuzzy.control costs ~28 ms and the skfuzzy-functions reference ~4 ms (0.5 ms at
resolution 0.01) per evaluation on this machine; the grids are sized to keep this file
under half a minute (the benchmark, bench_fuzzy.py, compares the same on more points).
"""
import inspect
import math

import numpy as np
import pytest
import skfuzzy
from skfuzzy import control as ctrl

from fmfc_ros.control.fuzzy import (
    INPUT_SETS, INPUT_TRIANGLES, INPUT_UNIVERSE, KD_RULES, KP_RULES, OUTPUT_SETS,
    OUTPUT_TRIANGLES, OUTPUT_UNIVERSE, FuzzyGainScheduler, FuzzyScaling,
    ReferenceFuzzyScheduler, _clipped_centroid, mamdani_with_skfuzzy_functions)

# The paper's tables, copied from its text independently of the module: rows e' NL..PL,
# columns e NL..PL.
PAPER_TABLE_1_KP = """
PVL PVL PVL PVL PVL
PML PML PML PL  PVL
PVS PVS PS  PMS PMS
PML PML PML PL  PVL
PVL PVL PVL PVL PVL
"""
PAPER_TABLE_2_KD = """
PVS PML PM  PL  PVL
PMS PML PL  PVL PVL
PM  PL  PL  PVL PVL
PML PVL PVL PVL PVL
PVL PVL PVL PVL PVL
"""
LABELS = ('NL', 'NS', 'ZE', 'PS', 'PL')
OUTPUT_PEAKS = [0.1 + k * 4.9 / 6 for k in range(7)]
TOLERANCE = 1e-3


def paper_table(text):
    return [line.split() for line in text.strip().splitlines()]


@pytest.fixture(scope='module')
def fast():
    return FuzzyGainScheduler(FuzzyScaling(1.0, 1.0, 1.0, 1.0))


@pytest.fixture(scope='module')
def reference():
    return ReferenceFuzzyScheduler()


def max_difference(fast, reference_gains, points):
    worst = 0.0
    where = None
    for e_n, de_n in points:
        kp, kd = fast.normalized_gains(e_n, de_n)
        kp_ref, kd_ref = reference_gains(e_n, de_n)
        diff = max(abs(kp - kp_ref), abs(kd - kd_ref))
        if diff > worst:
            worst, where = diff, (e_n, de_n)
    return worst, where


def grid(n):
    axis = np.linspace(-1.0, 1.0, n)
    return [(float(e), float(de)) for de in axis for e in axis]


# -- the paper's tables and sets ----------------------------------------------------------

@pytest.mark.parametrize('module_table, text, name', [
    (KP_RULES, PAPER_TABLE_1_KP, 'Table 1 (kp)'),
    (KD_RULES, PAPER_TABLE_2_KD, 'Table 2 (kd)'),
])
def test_rule_tables_match_the_paper_cell_by_cell(module_table, text, name):
    paper = paper_table(text)
    assert len(module_table) == 5 and all(len(row) == 5 for row in module_table)
    for i, rate_set in enumerate(LABELS):
        for j, error_set in enumerate(LABELS):
            assert module_table[i][j] == paper[i][j], (
                f"{name}: e' {rate_set}, e {error_set}: module says {module_table[i][j]}, "
                f"paper says {paper[i][j]}")


def test_sets_and_universes_are_those_of_the_paper():
    """Figures 4-5: five input and seven output triangles, evenly spaced on their universes,
    each foot at its neighbour's peak, half triangles at the ends (written out here)."""
    assert INPUT_SETS == LABELS
    assert OUTPUT_SETS == ('PVS', 'PS', 'PMS', 'PM', 'PML', 'PL', 'PVL')
    assert INPUT_UNIVERSE == (-1.0, 1.0)
    assert OUTPUT_UNIVERSE == (0.1, 5.0)
    np.testing.assert_allclose(INPUT_TRIANGLES, [
        [-1.0, -1.0, -0.5], [-1.0, -0.5, 0.0], [-0.5, 0.0, 0.5], [0.0, 0.5, 1.0], [0.5, 1.0, 1.0]],
        atol=1e-15)
    step = 4.9 / 6
    np.testing.assert_allclose(OUTPUT_TRIANGLES, [
        [0.1, 0.1, 0.1 + step], [0.1, 0.1 + step, 0.1 + 2 * step],
        [0.1 + step, 0.1 + 2 * step, 2.55], [0.1 + 2 * step, 2.55, 0.1 + 4 * step],
        [2.55, 0.1 + 4 * step, 5.0 - step], [0.1 + 4 * step, 5.0 - step, 5.0],
        [5.0 - step, 5.0, 5.0]], atol=1e-14)
    # Membership half-way between two peaks is 1/2 in each (skfuzzy's trimf as the reference).
    for abc, x in ((INPUT_TRIANGLES[1], -0.25), (INPUT_TRIANGLES[2], -0.25),
                   (OUTPUT_TRIANGLES[3], 2.55 + step / 2)):
        assert skfuzzy.trimf(np.array([x]), list(abc))[0] == pytest.approx(0.5, abs=1e-12)


def test_worked_example_e_ns_and_rate_ze_fires_kp_pvs_and_kd_pl(fast):
    row, col = LABELS.index('ZE'), LABELS.index('NS')
    assert (KP_RULES[row][col], KD_RULES[row][col]) == ('PVS', 'PL')
    # At exactly e_n = -0.5 (NS peak), e'_n = 0 (ZE peak) that rule alone fires at 1.
    kp, kd = fast.normalized_gains(-0.5, 0.0)
    p = OUTPUT_PEAKS
    assert kp == pytest.approx((0.1 + 0.1 + p[1]) / 3, abs=1e-12)   # centroid of PVS
    assert kd == pytest.approx((p[4] + p[5] + p[6]) / 3, abs=1e-12)  # centroid of PL
    assert kd == pytest.approx(p[5], abs=1e-12)


def test_kp_is_even_in_error_rate_because_table_1_rows_mirror(fast):
    rng = np.random.default_rng(7)
    for e_n, de_n in rng.uniform(-1.0, 1.0, (50, 2)):
        assert fast.normalized_gains(e_n, de_n)[0] == pytest.approx(
            fast.normalized_gains(e_n, -de_n)[0], abs=1e-12)


# -- the fast path is the exact centroid and agrees with skfuzzy ----------------------------

def dense_centroids(e_n, de_n, step=1e-5):
    """Mamdani min/min/max with trapezoidal centroids on a very fine output grid."""
    y = np.linspace(0.1, 5.0, int(round(4.9 / step)) + 1)
    x = np.array([e_n, de_n])
    mu_in = np.array([skfuzzy.interp_membership(np.linspace(-1, 1, 5), np.eye(5)[k], x)
                      for k in range(5)])  # the NL..PL triangles are the hat functions
    out = []
    for table in (KP_RULES, KD_RULES):
        cuts = np.zeros(7)
        for i in range(5):
            for j in range(5):
                k = OUTPUT_SETS.index(table[i][j])
                cuts[k] = max(cuts[k], min(mu_in[i, 1], mu_in[j, 0]))
        agg = np.zeros_like(y)
        for k, abc in enumerate(OUTPUT_TRIANGLES):
            agg = np.maximum(agg, np.minimum(cuts[k], skfuzzy.trimf(y, list(abc))))
        out.append(np.trapezoid(agg * y, y) / np.trapezoid(agg, y))
    return out


def test_fast_path_is_the_exact_continuous_centroid(fast):
    rng = np.random.default_rng(3)
    points = [(-0.5, 0.0), (0.25, -0.75), (0.1, 0.3)] + rng.uniform(-1, 1, (5, 2)).tolist()
    for e_n, de_n in points:
        expected = dense_centroids(e_n, de_n)
        # Sampling at 1e-5 leaves ~1e-10 at the kinks; measured: 3e-11.
        assert fast.normalized_gains(e_n, de_n) == pytest.approx(expected, abs=1e-8)


def test_fast_path_matches_skfuzzy_control_on_grid_and_random_points(fast, reference):
    # 9 x 9 holds the set peaks and the midpoints between them (where two rules tie);
    # the random points fall inside the cells.
    points = grid(9) + np.random.default_rng(2024).uniform(-1, 1, (100, 2)).tolist()
    worst, where = max_difference(fast, reference.normalized_gains, points)
    # Measured: 1.6e-6 (skfuzzy.control, input and output step 0.001).
    assert worst < TOLERANCE, f'max |fast - skfuzzy.control| = {worst:.3g} at {where}'


def test_fast_path_matches_skfuzzy_functions_on_dense_grid(fast):
    # 81 x 81 (step 0.025: holds peaks, midpoints and quarter points) at output step
    # 0.01, ~4 s; step 0.001 would take ~30 s.
    worst, where = max_difference(
        fast, lambda e, de: mamdani_with_skfuzzy_functions(e, de, resolution=0.01), grid(81))
    # Measured: 4.7e-5 at step 0.01 (1.4e-4 on a 201 x 201 grid).
    assert worst < TOLERANCE, f'max |fast - skfuzzy functions| = {worst:.3g} at {where}'


def test_fast_path_matches_skfuzzy_functions_at_default_resolution(fast):
    worst, where = max_difference(fast, mamdani_with_skfuzzy_functions, grid(21))
    # Measured: 4.7e-7 at step 0.001.
    assert worst < TOLERANCE, f'max |fast - skfuzzy functions| = {worst:.3g} at {where}'


def test_reference_scaled_gains_agree_with_fast_path(reference):
    scaling = FuzzyScaling(0.5, 2.0, 1.3, 0.7)
    fast = FuzzyGainScheduler(scaling)
    scaled_reference = ReferenceFuzzyScheduler(scaling)
    for error, rate in [(0.1, -0.4), (-0.3, 1.5), (2.0, -5.0)]:
        assert fast.gains(error, rate) == pytest.approx(scaled_reference.gains(error, rate),
                                                        abs=TOLERANCE)


def test_reference_relies_on_skfuzzy_default_min_and_max():
    defaults = inspect.signature(ctrl.Rule.__init__).parameters
    assert defaults['and_func'].default is np.fmin
    assert defaults['or_func'].default is np.fmax
    universe = np.linspace(0.1, 5.0, 11)
    consequent = ctrl.Consequent(universe, 'k')
    assert consequent.accumulation_method(0.2, 0.7) == 0.7
    assert consequent.defuzzify_method == 'centroid'


# -- saturation, scaling, range and validation ---------------------------------------------

def test_inputs_beyond_the_scales_give_the_universe_edge_gains():
    scaling = FuzzyScaling(error_scale=0.5, error_rate_scale=2.0, kp_scale=1.0, kd_scale=1.0)
    sched = FuzzyGainScheduler(scaling)
    for sign_e in (-1.0, 1.0):
        for rate in (-1.0, 0.3, 1.7):
            edge = sched.gains(sign_e * 0.5, rate)
            for far in (0.5000001, 0.8, 10.0, 1e9):
                assert sched.gains(sign_e * far, rate) == edge
    for sign_d in (-1.0, 1.0):
        edge = sched.gains(0.2, sign_d * 2.0)
        assert sched.gains(0.2, sign_d * 50.0) == edge
    assert sched.normalized_gains(3.0, -7.0) == sched.normalized_gains(1.0, -1.0)
    # ... and the edge is not a constant: the gains do change inside the universe.
    assert sched.gains(0.0, 0.0) != sched.gains(0.5, 0.0)


def test_scaling_normalises_inputs_and_multiplies_outputs(fast):
    scaling = FuzzyScaling(error_scale=0.4, error_rate_scale=3.0, kp_scale=2.5, kd_scale=0.2)
    sched = FuzzyGainScheduler(scaling)
    rng = np.random.default_rng(11)
    for e_n, de_n in rng.uniform(-1, 1, (20, 2)):
        kp_n, kd_n = fast.normalized_gains(e_n, de_n)
        kp, kd = sched.gains(e_n * 0.4, de_n * 3.0)
        assert kp == pytest.approx(2.5 * kp_n, rel=1e-12)
        assert kd == pytest.approx(0.2 * kd_n, rel=1e-12)


def test_outputs_stay_within_the_scaled_output_universe():
    scaling = FuzzyScaling(error_scale=1.5, error_rate_scale=0.8, kp_scale=3.0, kd_scale=0.5)
    sched = FuzzyGainScheduler(scaling)
    rng = np.random.default_rng(5)
    points = rng.uniform(-3, 3, (2000, 2)).tolist() + [(x * 1.5, y * 0.8) for x, y in grid(41)]
    for error, rate in points:
        kp, kd = sched.gains(error, rate)
        assert 0.1 * 3.0 <= kp <= 5.0 * 3.0
        assert 0.1 * 0.5 <= kd <= 5.0 * 0.5


@pytest.mark.parametrize('field', ['error_scale', 'error_rate_scale', 'kp_scale', 'kd_scale'])
@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf, 'big', None])
def test_invalid_scaling_raises_value_error_naming_the_field(field, bad):
    values = dict(error_scale=1.0, error_rate_scale=1.0, kp_scale=1.0, kd_scale=1.0)
    values[field] = bad
    with pytest.raises(ValueError, match=field):
        FuzzyScaling(**values)


@pytest.mark.parametrize('error, rate', [(math.nan, 0.0), (0.0, math.nan),
                                         (math.inf, 0.0), (0.0, -math.inf)])
def test_non_finite_inputs_raise_value_error(fast, reference, error, rate):
    with pytest.raises(ValueError, match='finite'):
        fast.gains(error, rate)
    with pytest.raises(ValueError, match='finite'):
        fast.normalized_gains(error, rate)
    with pytest.raises(ValueError, match='finite'):
        reference.gains(error, rate)
    with pytest.raises(ValueError, match='finite'):
        mamdani_with_skfuzzy_functions(error, rate)


def test_no_fired_rule_gives_the_universe_midpoint():
    # Cannot happen with saturated inputs on a complete partition; the guard still holds.
    cuts = np.zeros(len(OUTPUT_SETS))
    sets = np.ascontiguousarray(OUTPUT_TRIANGLES, dtype=np.float64).copy()
    assert _clipped_centroid(cuts, sets, 0.1, 5.0) == pytest.approx(2.55, abs=1e-15)
