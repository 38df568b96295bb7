"""The attitude loop alone (fmfc_ros/engine/step_response.py): the step metrics against analytic
responses, the roll step of today's PID and of mav_pid in both plant settings, and that the
printed figures do not depend on the window once it is config/step_response.yaml's."""
import math

import numpy as np
import pytest

from fmfc_ros.engine.step_response import (SETTINGS, StepSettings, attitude_alone_vehicle,
                                           attitude_step_response, held_tilt_drag, is_steady,
                                           load_step_settings, step_metrics)
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.model.vehicle import VehicleParams, World
from fmfc_ros.params.files import ParameterError
from fmfc_ros.reproduction.render import step_table
from fmfc_ros.reproduction.report import LONGER_WINDOW

LOOPS = ('pid', 'mav_pid')


@pytest.fixture(scope='module')
def params():
    return node_parameters(RunSpec())['attitude_controller']


@pytest.fixture(scope='module')
def settings():
    return load_step_settings()


@pytest.fixture(scope='module')
def responses(params, settings):
    """loop -> setting -> the step in config/step_response.yaml's window."""
    return {loop: {s: attitude_step_response(params, loop, s, settings) for s in SETTINGS}
            for loop in LOOPS}


@pytest.mark.parametrize('step', [1.0, -0.2])
def test_step_metrics_of_a_first_order_response(step):
    tau = 0.1
    t = np.arange(0.0, 1.0, 1e-4)
    m = step_metrics(t, step * (1.0 - np.exp(-t / tau)), step, 0.02, 0.2)
    assert m['rise_time_s'] == pytest.approx(tau * math.log(9.0), rel=1e-4)     # 10 % -> 90 %
    assert m['settling_time_s'] == pytest.approx(tau * math.log(50.0), rel=1e-4)  # 2 % band
    assert m['overshoot_percent'] == 0.0
    # The last 0.2 s of samples: the mean of -exp(-t/tau) over them, and a rising slope.
    end = t[-1]
    mean = -100.0 * tau * (math.exp(-(end - 0.2) / tau) - math.exp(-end / tau)) / 0.2
    assert m['steady_error_percent'] == pytest.approx(mean, rel=1e-3)
    assert m['drift_percent_per_s'] > 0.0 and not m['band_changes_in_steady_part']


def test_step_metrics_overshoot_of_an_underdamped_second_order_response():
    zeta, wn = 0.5, 20.0
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    t = np.arange(0.0, 2.0, 1e-4)
    y = 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                        * np.sin(wd * t))
    m = step_metrics(t, y, 1.0, 0.02, 0.5)
    assert m['overshoot_percent'] == pytest.approx(
        100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2)), rel=1e-4)   # 16.3 %
    assert 0.0 < m['settling_time_s'] < 1.0


def test_settling_is_the_last_exit_from_the_band_not_the_first_entry():
    """In the band from 0.3 s, out again from 1.2 s (a drift), back for good from 1.6 s."""
    t = np.arange(0.0, 3.0, 1e-3)
    y = np.where(t < 0.3, t / 0.3, 1.0) + np.where((t > 1.0) & (t < 2.0),
                                                   -0.05 * np.sin(np.pi * (t - 1.0)), 0.0)
    m = step_metrics(t, y, 1.0, 0.02, 0.5)
    last_exit = 2.0 - math.asin(0.4) / math.pi     # where -0.05 sin(pi (t - 1)) is back at -0.02
    assert m['settling_time_s'] == pytest.approx(last_exit, abs=2e-3)
    assert m['steady_error_percent'] == pytest.approx(0.0, abs=1e-12)


def test_step_metrics_report_inf_when_the_response_never_settles_or_rises():
    t = np.linspace(0.0, 1.0, 101)
    m = step_metrics(t, 0.5 * t, 1.0, 0.02, 0.25)
    assert m['settling_time_s'] == math.inf and m['rise_time_s'] == math.inf
    assert m['drift_percent_per_s'] == pytest.approx(50.0)
    assert not is_steady(m, 0.01)


@pytest.mark.parametrize('factor', sorted({1.25, LONGER_WINDOW, 3.0}))
def test_the_figures_do_not_change_when_the_window_is_lengthened(params, settings, responses,
                                                                 factor):
    """Flown again with a longer window than config/step_response.yaml's (the report checks
    LONGER_WINDOW times it), every response prints the same table (rise, settling,
    overshoot, steady-state error, drift), and every one was steady at the end of both."""
    assert LONGER_WINDOW >= 2.0
    longer = {loop: {s: attitude_step_response(params, loop, s, settings,
                                               window_s=factor * settings.window_s)
                     for s in SETTINGS} for loop in LOOPS}
    assert step_table(longer) == step_table(responses)
    for loop in LOOPS:
        for s in SETTINGS:
            assert responses[loop][s]['steady'] and longer[loop][s]['steady'], (loop, s)
            assert longer[loop][s]['window_s'] == factor * settings.window_s


def test_a_2_s_window_is_not_steady_and_prints_other_figures(params, settings, responses):
    """The window docs/results.md used before (2 s): mav_pid as flown is still moving at its
    end, the check says so, and its figures are not the long window's."""
    short = attitude_step_response(params, 'mav_pid', 'as_flown', settings, window_s=2.0,
                                   steady_part_s=0.5)
    assert not short['steady']
    assert short['settling_time_s'] < 2.0          # "settled": the first entry into the band
    assert responses['mav_pid']['as_flown']['settling_time_s'] == math.inf
    table = {'mav_pid': {'as_flown': short, 'attitude_alone':
                         responses['mav_pid']['attitude_alone']}}
    assert step_table(table) != step_table({'mav_pid': responses['mav_pid']})


def test_the_roll_steps_of_both_loops_in_both_settings(responses):
    """Measured here (100 Hz loop, 1 kHz plant, nominal Hummingbird, 40 s window):
    today's PID rises in 0.078 s and settles in 0.264 s (0.262 s with the attitude alone);
    mav_pid rises in 0.686 s and, as flown, ends 4.9 % short of the step, outside the band;
    with the attitude alone it settles in 2.275 s. mav_pid's slow pole: s^2 + 25 s + 60 has a
    root at -2.7 /s; today's PID is about 20 rad/s, damping 0.8."""
    for loop in LOOPS:
        for s in SETTINGS:
            r = responses[loop][s]
            assert r['overshoot_percent'] < 10.0, (loop, s)
            assert abs(r['drift_percent_per_s']) < 0.01, (loop, s)
        assert responses[loop]['attitude_alone']['settling_time_s'] < 5.0, loop
        assert abs(responses[loop]['attitude_alone']['steady_error_percent']) < 0.1, loop
    assert responses['pid']['as_flown']['settling_time_s'] < 1.0
    assert responses['pid']['as_flown']['rise_time_s'] \
        < responses['mav_pid']['as_flown']['rise_time_s']
    flown = responses['mav_pid']['as_flown']
    assert flown['settling_time_s'] == math.inf
    assert -6.0 < flown['steady_error_percent'] < -4.0      # rolled back towards level


def test_step_response_series_starts_level_at_every_control_instant(responses, settings):
    r = responses['mav_pid']['as_flown']
    assert r['step_rad'] == pytest.approx(math.radians(settings.step_deg))
    samples = int(round(settings.window_s * 100)) + 1      # 100 Hz control, both ends
    assert len(r['t_s']) == len(r['roll_rad']) == samples
    np.testing.assert_allclose(np.diff(r['t_s']), 0.01, atol=1e-12)
    assert r['t_s'][0] == 0.0 and r['roll_rad'][0] == 0.0


def test_attitude_alone_removes_the_moments_of_the_motion_through_the_air(params):
    vehicle = VehicleParams.from_params(params, 'test')
    alone = attitude_alone_vehicle(vehicle)
    assert (alone.rotor_height_m, alone.rotor_drag_coefficient_n_s2_m,
            alone.rolling_moment_coefficient_n_s2) == (0.0, 0.0, 0.0)
    assert alone.scaled(rotor_height_m=vehicle.rotor_height_m,
                        rotor_drag_coefficient_n_s2_m=vehicle.rotor_drag_coefficient_n_s2_m,
                        rolling_moment_coefficient_n_s2=vehicle.rolling_moment_coefficient_n_s2
                        ) == vehicle


def test_the_hub_drag_moment_of_a_held_tilt(params):
    """The velocity balances the tilt (lateral force m g tan(tilt)) and the roll moment is
    the hub height times the rotors' sideways drag, towards level."""
    vehicle = VehicleParams.from_params(params, 'test')
    tilt = math.radians(10.0)
    held = held_tilt_drag(params, tilt)
    v = held['velocity_body_m_s']
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[1] < 0.0
    rotor_drag = vehicle.rotor_count * held['rotor_speed_rad_s'] * vehicle.rotor_drag_coefficient_n_s2_m
    body = vehicle.body_drag_coefficient_n_s_m
    lateral = -(rotor_drag + body[1]) * v[1] * math.cos(tilt) + body[2] * v[2] * math.sin(tilt)
    gravity = World.from_params(params, 'test').gravity_m_s2
    assert lateral == pytest.approx(vehicle.mass_kg * gravity * math.tan(tilt), rel=1e-9)
    assert held['roll_moment_hub_n_m'] == pytest.approx(
        vehicle.rotor_height_m * rotor_drag * v[1], rel=1e-9)
    assert held['roll_moment_hub_n_m'] < 0.0


def test_the_settings_come_from_config_and_are_checked(tmp_path):
    s = load_step_settings()
    assert isinstance(s, StepSettings) and s.steady_part_s < s.window_s
    path = tmp_path / 'step.yaml'
    path.write_text('/**:\n  ros__parameters:\n    step_response:\n      step_deg: 10.0\n'
                    '      window_s: 5.0\n      steady_part_s: 5.0\n      settling_band: 0.02\n'
                    '      max_drift_percent_per_s: 0.01\n')
    with pytest.raises(ParameterError, match='steady_part_s = 5 must be shorter than'):
        load_step_settings([path])


@pytest.mark.parametrize('kwargs, message', [
    ({'controller_type': 'lqr'}, "'controller_type' = 'lqr' is not a known attitude controller"),
    ({'controller_type': 'pid', 'setting': 'held'}, "setting = 'held' is not one of"),
    ({'controller_type': 'pid', 'window_s': -1.0}, 'window_s = -1.0'),
    ({'controller_type': 'pid', 'window_s': 2.0, 'steady_part_s': 3.0}, 'steady_part_s = 3.0'),
])
def test_bad_arguments_are_refused_naming_them(params, kwargs, message):
    with pytest.raises(ValueError, match=message):
        attitude_step_response(params, **kwargs)
