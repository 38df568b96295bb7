"""Model-free control (Sec. 4.1): iPD with fixed gains and FiPD with fuzzy gains.

Per axis, with the ultra-local model x'' = F + lambda u (n = 2, eq. 18),

    F_hat = x''_hat - lambda u_prev                       (eq. 15; eq. 19's "+" is a typo)
    u     = -(F_hat - x''_d + kp e + kd e') / lambda       (eq. 20, 25, 26)

with e = x - x_d, u_prev the input actually applied last period (after saturation) and
F_hat from ``fmfc_ros.control.estimators``. For x and y, u is a horizontal acceleration
mapped to roll and pitch by the position loop; for z it is the thrust u1 (N). iPD uses
Table 4's gains; FiPD takes kp and kd from the fuzzy scheduler of Sec. 4.2 every step.
"""
from __future__ import annotations

from typing import Any, Mapping

from numba import njit

from fmfc_ros.control.estimators import ESTIMATORS, UltraLocalEstimator, make_filter
from fmfc_ros.control.fuzzy import FuzzyGainScheduler, FuzzyScaling
from fmfc_ros.control.position import (COMMON_INTERNALS, AxisErrors, PositionController,
                                       PositionLoopConfig, VehicleEstimate)
from fmfc_ros.params.spec import Spec, read_params

AXES = ('x', 'y', 'z')


def _axes(name: str, description: str, unit: str, low: float = 0.0, low_open: bool = True,
          high: float = 1.0e4) -> Spec:
    return Spec(name, 'float[]', description + ' (x, y, z)', unit, low=low, low_open=low_open,
                high=high, length=3)


MODEL_FREE_SPECS = (
    _axes('model_free.lambda', 'non-physical input gain lambda of x\'\' = F + lambda u',
          'x, y: 1; z: 1/(N s^2)'),
    Spec('model_free.lambda_mass_kg', 'float', 'the vehicle mass the z value of '
         'model_free.lambda is chosen for: lambda_z flown = lambda_z * this / the nominal '
         "vehicle's mass (lambda_z stands for 1/m, the one physical constant of the model); "
         '0: never rescaled', 'kg', low=0.0, high=100.0),
    Spec('model_free.estimator', 'str', 'how F_hat is filtered', choices=ESTIMATORS),
    _axes('model_free.lowpass_time_constant_s', 'time constant of each low-pass section', 's',
          high=10.0),
    Spec('model_free.lowpass_order', 'int', 'number of cascaded first-order sections', '',
         low=1, high=4),
    _axes('model_free.algebraic_window_s', 'window of the algebraic estimator', 's', high=10.0),
)

IPD_SPECS = (
    _axes('ipd.kp', 'proportional gain of the auxiliary PD (Table 4)', '1/s^2', low_open=False),
    _axes('ipd.kd', 'derivative gain of the auxiliary PD (Table 4)', '1/s', low_open=False),
    Spec('ipd.ground_idle', 'bool', 'no thrust while the reference asks to stay on the ground'),
)


@njit(cache=True)
def model_free_input(f_hat: float, reference_acceleration: float, error: float,
                     error_rate: float, kp: float, kd: float, gain_lambda: float) -> float:
    """The model-free law (eq. 20): u = -(F_hat - x''_d + kp e + kd e') / lambda."""
    return -(f_hat - reference_acceleration + kp * error + kd * error_rate) / gain_lambda


def scaled_lambda(gain_lambda, lambda_mass_kg: float, nominal_mass_kg: float):
    """lambda with its z value rescaled from the mass it was chosen for to the nominal
    vehicle's (x and y are accelerations per acceleration: no mass in them). The ratio is
    formed first, so the vehicle lambda was chosen for keeps it bit for bit."""
    if lambda_mass_kg <= 0.0:
        return tuple(gain_lambda)
    return (gain_lambda[0], gain_lambda[1], gain_lambda[2] * (lambda_mass_kg / nominal_mass_kg))


def fuzzy_specs(prefix: str) -> tuple[Spec, ...]:
    return (
        _axes(f'{prefix}.error_scale_m', 'error giving normalised input 1 (saturated beyond)', 'm'),
        _axes(f'{prefix}.error_rate_scale_m_s', 'error rate giving normalised input 1', 'm/s'),
        _axes(f'{prefix}.kp_scale', 'kp = kp_scale * fuzzy output in [0.1, 5]', '1/s^2'),
        _axes(f'{prefix}.kd_scale', 'kd = kd_scale * fuzzy output in [0.1, 5]', '1/s'),
        Spec(f'{prefix}.ground_idle', 'bool', 'no thrust while the reference asks to stay on '
             'the ground'),
    )


FIPD_SPECS = fuzzy_specs('fipd')


def fuzzy_schedulers(values: Mapping[str, Any], prefix: str) -> tuple[FuzzyGainScheduler, ...]:
    return tuple(
        FuzzyGainScheduler(FuzzyScaling(
            error_scale=values[f'{prefix}.error_scale_m'][k],
            error_rate_scale=values[f'{prefix}.error_rate_scale_m_s'][k],
            kp_scale=values[f'{prefix}.kp_scale'][k],
            kd_scale=values[f'{prefix}.kd_scale'][k]))
        for k in range(3))


class ModelFreeController(PositionController):
    """The model-free law on x, y, z; subclasses choose kp and kd."""

    internal_names = tuple(f'{q}_{a}' for q in ('kp', 'kd', 'f_hat', 'f_raw') for a in AXES) \
        + COMMON_INTERNALS

    def __init__(self, loop: PositionLoopConfig, values: Mapping[str, Any], ground_idle: bool) -> None:
        super().__init__(loop, ground_idle)
        self.gain_lambda = scaled_lambda(values['model_free.lambda'],
                                         values['model_free.lambda_mass_kg'], loop.nominal_mass_kg)
        self._estimators = tuple(
            UltraLocalEstimator(self.gain_lambda[k], make_filter(
                values['model_free.estimator'],
                values['model_free.lowpass_time_constant_s'][k],
                values['model_free.lowpass_order'],
                values['model_free.algebraic_window_s'][k],
                loop.control_period_s))
            for k in range(3))
        self.kp = [0.0, 0.0, 0.0]
        self.kd = [0.0, 0.0, 0.0]
        #: The first step after a swap from a controller of another kind aligns F_hat.
        self._align = False

    def _gains(self, axis: int, error: float, error_rate: float) -> tuple[float, float]:
        raise NotImplementedError

    def start_from(self, previous: PositionController) -> None:
        """Bumpless transfer. From another model-free controller the estimate of F carries
        over (the plant did not change): restarting it as if the vehicle were not
        accelerating made the thrust step by up to 0.095 N per step for a few steps after
        a swap at t = 18 s on the square, where the vehicle accelerates."""
        super().start_from(previous)
        if isinstance(previous, ModelFreeController):
            for mine, theirs, u in zip(self._estimators, previous._estimators, self.applied):
                mine.continue_from(theirs, u)
        else:
            self._align = not self.idle

    def _virtual_inputs(self, est: VehicleEstimate, errors: AxisErrors, dt_s: float):
        u = [0.0, 0.0, 0.0]
        align, self._align = self._align, False
        for k in range(3):
            e, de = errors.error_m[k], errors.error_rate_m_s[k]
            if align:
                # After a controller of another kind (lee, fuzzy_pid, a plugin), the steady
                # restart F = -lambda u leaves the PD term to jump in at once (0.27 rad of
                # roll after lee at t = 33 s on the square): F_hat starts where the first
                # input is the applied one, and the estimator's filter then moves it to the
                # measured F, bringing the PD term in over its time constant.
                kp, kd = self._gains(k, e, de)
                self._estimators[k].reset(self.applied[k], errors.reference_acceleration_m_s2[k]
                                          - kp * e - kd * de)
                f_hat = self._estimators[k].update(est.velocity_m_s[k], dt_s, self.applied[k])
            else:
                f_hat = self._estimators[k].update(est.velocity_m_s[k], dt_s, self.applied[k])
                kp, kd = self._gains(k, e, de)
            self.kp[k], self.kd[k] = kp, kd
            u[k] = model_free_input(f_hat, errors.reference_acceleration_m_s2[k], e, de, kp, kd,
                                    self.gain_lambda[k])
        return u[0], u[1], u[2]

    def _reset_state(self, applied) -> None:
        # Steady assumption: the applied inputs held the vehicle at constant velocity. For
        # z that means x'' = 0 under thrust u1, i.e. F = -lambda_z u1.
        self._align = False
        for k in range(3):
            self._estimators[k].reset(applied[k])

    def internals(self) -> dict[str, float]:
        out = {}
        for k, a in enumerate(AXES):
            out[f'kp_{a}'] = self.kp[k]
            out[f'kd_{a}'] = self.kd[k]
            out[f'f_hat_{a}'] = self._estimators[k].f_hat
            out[f'f_raw_{a}'] = self._estimators[k].f_raw
        out.update(self.common_internals())
        return out


class IpdController(ModelFreeController):
    """iPD: the model-free law with Table 4's fixed gains."""

    name = 'ipd'
    SPECS = MODEL_FREE_SPECS + IPD_SPECS

    def __init__(self, loop: PositionLoopConfig, params: Mapping[str, Any], where: str) -> None:
        values = read_params(MODEL_FREE_SPECS + IPD_SPECS, params, where, allow_unknown=True)
        super().__init__(loop, values, values['ipd.ground_idle'])
        self._kp_fixed = values['ipd.kp']
        self._kd_fixed = values['ipd.kd']

    def _gains(self, axis: int, error: float, error_rate: float) -> tuple[float, float]:
        return self._kp_fixed[axis], self._kd_fixed[axis]


class FipdController(ModelFreeController):
    """FiPD: the model-free law with kp, kd from the fuzzy scheduler (Sec. 4.2)."""

    name = 'fipd'
    SPECS = MODEL_FREE_SPECS + FIPD_SPECS

    def __init__(self, loop: PositionLoopConfig, params: Mapping[str, Any], where: str) -> None:
        values = read_params(MODEL_FREE_SPECS + FIPD_SPECS, params, where, allow_unknown=True)
        super().__init__(loop, values, values['fipd.ground_idle'])
        self._schedulers = fuzzy_schedulers(values, 'fipd')

    def _gains(self, axis: int, error: float, error_rate: float) -> tuple[float, float]:
        return self._schedulers[axis].gains(error, error_rate)
