"""The attitude loop alone (fmfc_ros/engine/step_response.py): the step metrics against analytic
responses, and a 10 degree roll step with today's PID and with mav_pid."""
import math

import numpy as np
import pytest

from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.step_response import attitude_step_response, step_metrics


@pytest.fixture(scope='module')
def params():
    return node_parameters(RunSpec())['attitude_controller']


@pytest.fixture(scope='module')
def responses(params):
    return {name: attitude_step_response(params, name) for name in ('pid', 'mav_pid')}


@pytest.mark.parametrize('step', [1.0, -0.2])
def test_step_metrics_of_a_first_order_response(step):
    tau = 0.1
    t = np.arange(0.0, 1.0, 1e-4)
    m = step_metrics(t, step * (1.0 - np.exp(-t / tau)), step)
    assert m['rise_time_s'] == pytest.approx(tau * math.log(9.0), rel=1e-4)     # 10 % -> 90 %
    assert m['settling_time_s'] == pytest.approx(tau * math.log(50.0), rel=1e-4)  # 2 % band
    assert m['overshoot_percent'] == 0.0


def test_step_metrics_overshoot_of_an_underdamped_second_order_response():
    zeta, wn = 0.5, 20.0
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    t = np.arange(0.0, 2.0, 1e-4)
    y = 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                        * np.sin(wd * t))
    m = step_metrics(t, y, 1.0)
    assert m['overshoot_percent'] == pytest.approx(
        100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2)), rel=1e-4)   # 16.3 %
    assert 0.0 < m['settling_time_s'] < 1.0


def test_step_metrics_report_inf_when_the_response_never_settles_or_rises():
    t = np.linspace(0.0, 1.0, 101)
    m = step_metrics(t, 0.5 * t, 1.0)
    assert m['settling_time_s'] == math.inf and m['rise_time_s'] == math.inf


def test_both_controllers_settle_to_a_10_degree_roll_step_and_todays_pid_rises_faster(responses):
    """Measured here (100 Hz loop, 1 kHz plant, nominal Hummingbird, 2 s):
    today's PID rise 0.078 s, settling 0.264 s, overshoot 4.5 %;
    mav_pid rise 0.686 s, settling 1.086 s, overshoot 1.4 %.
    mav_pid's slow pole: s^2 + 25 s + 60 has a root at -2.7 /s; today's PID is about
    20 rad/s, damping 0.8."""
    for name, r in responses.items():
        assert r['settling_time_s'] < 2.0, name
        assert r['overshoot_percent'] < 10.0, name
        assert abs(r['roll_rad'][-1] - r['step_rad']) <= 0.02 * r['step_rad'], name
    assert responses['pid']['rise_time_s'] < responses['mav_pid']['rise_time_s']


def test_step_response_series_starts_level_at_every_control_instant(responses):
    r = responses['mav_pid']
    assert r['step_rad'] == pytest.approx(math.radians(10))
    assert len(r['t_s']) == len(r['roll_rad']) == 201
    np.testing.assert_allclose(np.diff(r['t_s']), 0.01, atol=1e-12)
    assert r['t_s'][0] == 0.0 and r['roll_rad'][0] == 0.0


@pytest.mark.parametrize('kwargs, message', [
    ({'controller_type': 'lqr'}, "'controller_type' = 'lqr' is not a known attitude controller"),
    ({'controller_type': 'pid', 'step_rad': 0.0}, 'step_rad = 0.0'),
    ({'controller_type': 'pid', 'step_rad': math.nan}, 'step_rad = nan'),
    ({'controller_type': 'pid', 'duration_s': -1.0}, 'duration_s = -1.0'),
])
def test_bad_arguments_are_refused_naming_them(params, kwargs, message):
    with pytest.raises(ValueError, match=message):
        attitude_step_response(params, **kwargs)
