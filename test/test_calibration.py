"""The calibration study's search and verdict (fmfc_ros.reproduction.calibration); its
figures in docs/results.md are recomputed by test_documents.py."""
import math

import pytest

from fmfc_ros.reproduction import calibration as cal
from fmfc_ros.reproduction.paper import TABLE_5


def fake_fit(ise_of_value, ended_above=math.inf):
    def run(candidate, value, duration_s):
        return {'ise': ise_of_value(value),
                'end_reason': 'tilted (safety.max_tilt_rad) at t = 1 s' if value > ended_above else None}
    return run


@pytest.mark.parametrize('log_scale', [False, True])
def test_the_bisection_finds_the_value_that_gives_the_papers_fitted_cell(monkeypatch, log_scale):
    target = TABLE_5[cal.FIT_CELL][0]
    # ISE falls with the value through the target at 0.37 (a bandwidth-like unknown).
    monkeypatch.setattr(cal, '_fit_run', fake_fit(lambda v: target * (0.37 / v) ** 3))
    c = cal.Candidate('x', 'test', '', 0.1, 1.0, lambda v: {}, log_scale=log_scale)
    fit = cal.calibrate(c)
    assert fit['value'] == pytest.approx(0.37, rel=1e-3)
    assert abs(fit['fitted_ise'] / target - 1) <= cal.SEARCH_TOLERANCE


def test_a_run_that_leaves_the_limits_counts_as_above_and_a_bracket_without_the_target_fails(
        monkeypatch):
    target = TABLE_5[cal.FIT_CELL][0]
    # ISE rises with the value (noise-like); beyond 3 the runs end early with a small ISE.
    monkeypatch.setattr(cal, '_fit_run', fake_fit(lambda v: 0.05 + 0.1 * v if v <= 3 else 0.01,
                                                  ended_above=3.0))
    fit = cal.calibrate(cal.Candidate('x', 'test', '', 0.0, 4.0, lambda v: {}))
    assert fit['value'] == pytest.approx((target - 0.05) / 0.1, rel=1e-2)
    monkeypatch.setattr(cal, '_fit_run', fake_fit(lambda v: 0.01 * v))
    assert cal.calibrate(cal.Candidate('y', 'test', '', 0.0, 4.0, lambda v: {}))['value'] is None


def rows(ratio_of):
    return [{'trajectory': 'square', 'scenario': s, 'controller': c, 'ise': p * ratio_of(s, c),
             'isci': 1.0, 'ratio': ratio_of(s, c), 'end_reason': None}
            for (s, c), (p, _) in TABLE_5.items()]


def test_fits_count_the_eleven_predictions_and_the_best_candidate_wins_on_them():
    exact = rows(lambda s, c: 1.0)
    assert cal.fits(exact) == (11, 11)
    half = rows(lambda s, c: 1.0 if c == 'fipd' else 1.5)      # iPD, Fuzzy PID 50 % off
    assert cal.fits(half) == (3, 11)
    left = rows(lambda s, c: 1.0)
    left[0]['end_reason'] = 'left the geofence'
    assert cal.fits(left) == (10, 11)
    fit = {'fitted_ise': TABLE_5[cal.FIT_CELL][0], 'runs': 9, 'rise_time_s': None, 'rise_times_s': {},
           'bracket': (0.0, 4.0), 'bracket_ise': (0.1, 0.2)}
    calibrations = [{**fit, 'candidate': 'a', 'value': 1.0, 'rows': half},
                    {**fit, 'candidate': 'b', 'value': 2.0, 'rows': exact},
                    {**fit, 'candidate': 'c', 'value': None, 'rows': []}]
    assert cal.best_candidate(calibrations)['candidate'] == 'b'
    assert cal.headline_line(calibrations).endswith('predicts 11 of the other 11 cells within 20%: yes.')
    sentences = cal.calibration_sentences(calibrations, baseline=half)
    assert 'b at 2' in sentences[1] and '11 of 11 predicted cells' in sentences[1]
    assert 'toward the paper' in sentences[1]
    assert sentences[2].startswith('c: no value in [0, 4] gives FiPD')
    assert sentences[-1].startswith('Verdict: of 3 candidate unknowns, b fits best (11 of 11')
