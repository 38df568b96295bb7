"""The model-free law and its estimators, on their own and in the linear loop model."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmfc_ros.control.estimators import (LowPassFilter, ParabolicWindowFilter, PassThrough,
                                         UltraLocalEstimator)
from fmfc_ros.control.model_free import model_free_input
from fmfc_ros.control.stability import gain_margin, spectral_radius
from fmfc_ros.control.stability import configured_loops as stability_loops
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.flight import simulate


def double_integrator_run(period_s, duration_s, kp, kd, gain, f_of_t, filter_=None):
    """x'' = F(t) + gain * u with u held over each period; the law regulates x to 0."""
    estimator = UltraLocalEstimator(gain, filter_ or PassThrough())
    x, v, u_applied = 0.3, -0.2, 0.0
    times, errors, rates, residuals = [], [], [], []
    n = int(round(duration_s / period_s))
    for k in range(n):
        t = k * period_s
        f_hat = estimator.update(v, period_s if k else 0.0, u_applied)
        u = model_free_input(f_hat, 0.0, x, v, kp, kd, gain)
        times.append(t)
        errors.append(x)
        rates.append(v)
        # Exact integration over the period with F evaluated by the ODE solver.
        sol = solve_ivp(lambda s, y: [y[1], f_of_t(s) + gain * u], (t, t + period_s), [x, v],
                        rtol=1e-11, atol=1e-13)
        x, v = sol.y[0, -1], sol.y[1, -1]
        residuals.append(f_of_t(t) - f_hat)
        u_applied = u
    return np.array(times), np.array(errors), np.array(rates), np.array(residuals)


def test_model_free_loop_follows_its_analytic_error_dynamics_on_a_double_integrator():
    # With F constant, F_hat = F_raw is exact after the first period, so the error obeys
    # e'' + kd e' + kp e = 0 up to the sampling (first order in the period).
    kp, kd, gain, force = 4.0, 2.5, 1.0, 3.0
    worst = []
    for period in (0.01, 0.005):
        t, e, de, residual = double_integrator_run(period, 6.0, kp, kd, gain, lambda s: force)
        assert np.max(np.abs(residual[1:])) < 1e-9
        analytic = solve_ivp(lambda s, y: [y[1], -kd * y[1] - kp * y[0]], (t[1], t[-1]),
                             [e[1], de[1]], t_eval=t[1:], rtol=1e-11, atol=1e-13).y[0]
        worst.append(np.max(np.abs(e[1:] - analytic)))
    assert worst[0] < 5e-3
    assert 1.7 < worst[0] / worst[1] < 2.3, worst  # first-order convergence to the ODE


def test_error_dynamics_are_driven_by_the_estimation_error():
    # With a time-varying F the residual F - F_hat drives e'' + kd e' + kp e = F - F_hat.
    kp, kd, gain = 4.0, 2.5, 2.0
    force = lambda s: 2.0 * math.sin(1.5 * s)  # noqa: E731
    period = 0.002
    t, e, de, residual = double_integrator_run(period, 6.0, kp, kd, gain, force)
    held = lambda s: residual[min(int(s / period), len(residual) - 1)]  # noqa: E731
    predicted = solve_ivp(lambda s, y: [y[1], -kd * y[1] - kp * y[0] + held(s)], (t[1], t[-1]),
                          [e[1], de[1]], t_eval=t[1:], max_step=period / 4).y[0]
    assert np.max(np.abs(residual[2:])) > 1e-3  # F changes, so the estimate lags it
    assert np.max(np.abs(e[1:] - predicted)) < 2e-3


def test_lowpass_and_parabolic_filters_have_unit_dc_gain():
    for f in (LowPassFilter(0.1, 2), ParabolicWindowFilter(0.3, 0.01)):
        f.reset(0.0)
        y = [f.update(1.5, 0.01) for _ in range(500)]
        assert y[-1] == pytest.approx(1.5, rel=1e-9)
        assert y[0] < 1.5


def test_estimator_reset_puts_it_in_steady_state_for_the_applied_command():
    est = UltraLocalEstimator(5.0, LowPassFilter(0.02, 1))
    est.reset(7.0)
    assert est.f_hat == -35.0
    # Constant velocity under the same command keeps F_hat where it is.
    for k in range(10):
        assert est.update(0.0, 0.01 if k else 0.0, 7.0) == pytest.approx(-35.0)


@pytest.mark.parametrize('successor', [
    lambda: UltraLocalEstimator(2.0, LowPassFilter(0.1, 2)),      # same filter shape
    lambda: UltraLocalEstimator(2.0, LowPassFilter(0.05, 3)),     # another shape: restarts
    lambda: UltraLocalEstimator(2.0, ParabolicWindowFilter(0.3, 0.01)),
])
def test_an_estimator_taking_over_continues_the_measured_acceleration(successor):
    """The swap's estimator transfer: the plant's acceleration x'' = F + lambda u is what
    both estimate, so it carries over whatever the successor's lambda; and the successor
    measures the next interval (it keeps the previous velocity)."""
    dt, u = 0.01, 3.0
    previous = UltraLocalEstimator(5.0, LowPassFilter(0.1, 2))
    previous.reset(u)
    velocity = 0.0
    for _ in range(200):              # accelerating at 0.8 m/s^2 under u: F = 0.8 - 5 u
        velocity += 0.8 * dt
        previous.update(velocity, dt, u)
    assert previous.f_hat + 5.0 * u == pytest.approx(0.8, rel=1e-6)
    est = successor()
    est.continue_from(previous, u)
    assert est.f_hat + 2.0 * u == pytest.approx(0.8, rel=1e-6)
    # The first interval after the swap is measured (2 m/s^2 now): the previous velocity
    # carried over.
    velocity += 2.0 * dt
    est.update(velocity, dt, u)
    assert est.f_raw + 2.0 * u == pytest.approx(2.0, rel=1e-6)
    # A reset instead (the steady assumption) would have forgotten the acceleration.
    fresh = successor()
    fresh.reset(u)
    assert fresh.f_hat + 2.0 * u == 0.0


def configured_loops():
    params = node_parameters(RunSpec())
    pos, att = params['position_controller'], params['attitude_controller']
    horizontal, vertical = stability_loops(pos, att)
    return horizontal, vertical, pos


@pytest.mark.parametrize('motor_tau', [0.0125, 0.025])
def test_configured_estimator_keeps_a_gain_margin_above_1_5(motor_tau):
    from dataclasses import replace
    horizontal, vertical, _ = configured_loops()
    h = replace(horizontal, motor_time_constant_s=motor_tau)
    v = replace(vertical, motor_time_constant_s=motor_tau)
    assert gain_margin(h, 'horizontal') > 1.5
    assert gain_margin(v, 'vertical') > 5.0


def test_raw_estimate_destabilises_the_horizontal_loop_as_docs_paper_warns():
    from dataclasses import replace
    horizontal, _, _ = configured_loops()
    raw = replace(horizontal, estimator='raw')
    assert spectral_radius(raw, 'horizontal') > 1.0
    assert gain_margin(raw, 'horizontal') == 0.0


@pytest.mark.parametrize('time_constant_s, stable', [(0.02, False), (0.1, True)])
def test_linear_margin_predicts_the_nonlinear_engine(time_constant_s, stable):
    from dataclasses import replace
    horizontal, _, pos = configured_loops()
    predicted = spectral_radius(replace(horizontal, lowpass_time_constant_s=time_constant_s),
                                'horizontal') < 1.0
    taus = [time_constant_s, time_constant_s, pos['model_free.lowpass_time_constant_s'][2]]
    # The first 16 s of the square: take-off and the first x leg excite the x loop.
    result = simulate(RunSpec(controller='ipd', duration_s=16.0, overrides={
        'position_controller': {'model_free.lowpass_time_constant_s': taus}}))
    flew = max(result.metrics.max_abs_error_m[:2]) < 0.1
    assert predicted is stable and flew is stable


def test_scheduled_radii_find_where_a_scheduler_reaches_an_unstable_gain_pair():
    """radii[i, j] belongs to e_n = grid[i], de_n = grid[j]: a scheduler that multiplies kp
    by 30 (unstable: radius 1.04) for e_n > 0.5 and kd by 30 (1.03) for de_n < -0.5 is
    flagged exactly there, and nowhere else (Table 4's gains alone: radius 0.97)."""
    from fmfc_ros.control.stability import scheduled_radii
    _, vertical, _ = configured_loops()

    def gains(e_n, de_n):
        return (vertical.kp * (30.0 if e_n > 0.5 else 1.0),
                vertical.kd * (30.0 if de_n < -0.5 else 1.0))
    grid, radii = scheduled_radii(vertical, 'vertical', gains, 9)
    assert radii.shape == (9, 9)
    expected_unstable = (grid[:, None] > 0.5) | (grid[None, :] < -0.5)
    assert expected_unstable.any() and not expected_unstable.all()
    np.testing.assert_array_equal(radii > 1.0, expected_unstable)


