"""Estimating the ultra-local model F of x'' = F + lambda u (paper eqs. 15, 18, 19, 27).

From measured velocity alone (odometry), each control period gives a raw estimate over
the last interval,

    F_raw,k = (v_k - v_{k-1}) / dt_k - lambda u_{k-1},

with u_{k-1} the command actually applied during that interval (after saturation).
Fliess and Join estimate F from x''_hat and u filtered *identically*; because the
filter is linear, that is the same as filtering F_raw, which is what both estimators
here do:

- ``lowpass``: a cascade of ``order`` first-order low-pass sections with time constant
  ``tau`` (exactly discretised, alpha = exp(-dt/tau)).
- ``algebraic``: Fliess-Join's algebraic estimator over a sliding window T. Weighting
  v' = F + lambda u by tau (T - tau), which vanishes at both ends, and integrating by
  parts gives F = sum_j W_j F_raw,j / sum_j W_j with W_j the integral of tau (T - tau)
  over interval j: a parabolic-window FIR average of F_raw.

Why filter at all (docs/paper.md): with the raw estimate, the law u_k = -(F_hat - x''_d +
kp e + kd e') / lambda makes u an integrator of the acceleration error with gain
1 / (lambda dt) = 100 s^-1 at 100 Hz, which the attitude loop's lag cannot follow. A
filter of time constant tau lowers that gain to about 1 / (lambda tau).
``fmfc_ros.control.stability`` computes the resulting stability margin.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

ESTIMATORS = ('lowpass', 'algebraic', 'raw')


@njit(cache=True)
def raw_estimate(velocity, velocity_prev, dt_s, gain_lambda, applied_u_prev):
    """F_raw over the last interval: (v_k - v_{k-1}) / dt - lambda u_{k-1}."""
    accel = (velocity - velocity_prev) / dt_s
    return accel - gain_lambda * applied_u_prev


@njit(cache=True)
def lowpass_update(stages, x, dt_s, time_constant_s):
    """The cascade's sections (in place) after input ``x``; returns the output."""
    gain = 1.0 - math.exp(-dt_s / time_constant_s)
    for i in range(stages.shape[0]):
        stages[i] += gain * (x - stages[i])
        x = stages[i]
    return x


@njit(cache=True)
def window_update(weights, history, head, x):
    """The parabolic window's ring buffer (``history``, its newest entry at ``head``) after
    input ``x``, averaged oldest first; returns (new head, average)."""
    n = history.shape[0]
    head = (head + 1) % n
    history[head] = x
    total = 0.0
    for j in range(n):
        total += weights[j] * history[(head + 1 + j) % n]
    return head, total


class LowPassFilter:
    """``order`` cascaded first-order sections; unit DC gain."""

    def __init__(self, time_constant_s: float, order: int) -> None:
        if not (time_constant_s > 0.0) or order < 1:
            raise ValueError(f'low-pass filter needs time_constant_s > 0 and order >= 1, got '
                             f'{time_constant_s}, {order}')
        self.time_constant_s = float(time_constant_s)
        self._stages = np.zeros(order)

    def reset(self, value: float) -> None:
        self._stages[:] = value

    def continue_from(self, other, offset: float) -> bool:
        """Take ``other``'s state shifted by ``offset``; False if it has another shape."""
        if type(other) is not LowPassFilter or len(other._stages) != len(self._stages):
            return False
        self._stages = other._stages + offset
        return True

    def update(self, x: float, dt_s: float) -> float:
        return lowpass_update(self._stages, float(x), float(dt_s), self.time_constant_s)


class ParabolicWindowFilter:
    """FIR average with the weights of Fliess-Join's algebraic estimator."""

    def __init__(self, window_s: float, dt_s: float) -> None:
        n = int(round(window_s / dt_s))
        if n < 2:
            raise ValueError(f'algebraic window {window_s} s must span at least 2 periods of {dt_s} s')
        big_t = n * dt_s
        # Integral of tau (T - tau) over [j dt, (j+1) dt]; oldest interval first.
        def primitive(t: float) -> float:
            return big_t * t * t / 2.0 - t ** 3 / 3.0
        weights = [primitive((j + 1) * dt_s) - primitive(j * dt_s) for j in range(n)]
        total = sum(weights)
        self._weights = np.array([w / total for w in weights])
        # A ring buffer, the newest entry at _head (so the oldest at _head + 1).
        self._history = np.zeros(n)
        self._head = n - 1

    def reset(self, value: float) -> None:
        self._history[:] = value   # equal values: any slot is the oldest

    def continue_from(self, other, offset: float) -> bool:
        """Take ``other``'s window shifted by ``offset``; False if it has another shape."""
        if type(other) is not ParabolicWindowFilter or len(other._history) != len(self._history):
            return False
        self._history = other._history + offset
        self._head = other._head
        return True

    def update(self, x: float, dt_s: float) -> float:  # noqa: ARG002 - fixed-step FIR
        self._head, value = window_update(self._weights, self._history, self._head, float(x))
        return value


class PassThrough:
    """No filtering: the raw estimate (the paper's text read literally; unstable here)."""

    def reset(self, value: float) -> None:
        pass

    def continue_from(self, other, offset: float) -> bool:  # noqa: ARG002 - no state
        return True

    def update(self, x: float, dt_s: float) -> float:  # noqa: ARG002
        return x


class UltraLocalEstimator:
    """F_hat for one axis from measured velocity and the previously applied command."""

    def __init__(self, gain_lambda: float, filter_) -> None:
        self.gain_lambda = float(gain_lambda)
        self._filter = filter_
        self._velocity_prev: float | None = None
        self.f_hat = 0.0
        self.f_raw = 0.0

    def reset(self, applied_u: float = 0.0, acceleration: float = 0.0) -> None:
        """Restart as if steady with ``acceleration`` under command ``applied_u``."""
        self._velocity_prev = None
        self.f_raw = acceleration - self.gain_lambda * applied_u
        self.f_hat = self.f_raw
        self._filter.reset(self.f_raw)

    def continue_from(self, previous: 'UltraLocalEstimator', applied_u: float) -> None:
        """Bumpless transfer: carry on from another estimator of the same axis. The plant
        is the same, so its measured acceleration x''_hat = F + lambda u carries over and
        F shifts by (lambda_previous - lambda) u, with u the last applied input: exact
        while u held over the filter's memory, else approximate (FiPD and iPD share
        ``model_free.lambda``: no shift); a filter of another shape restarts at the
        shifted estimate."""
        offset = (previous.gain_lambda - self.gain_lambda) * applied_u
        self._velocity_prev = previous._velocity_prev
        self.f_raw = previous.f_raw + offset
        self.f_hat = previous.f_hat + offset
        if not self._filter.continue_from(previous._filter, offset):
            self._filter.reset(self.f_hat)

    def update(self, velocity: float, dt_s: float, applied_u_prev: float) -> float:
        if self._velocity_prev is None or dt_s <= 0.0:
            # No interval yet: nothing measured about the acceleration.
            self._velocity_prev = velocity
            return self.f_hat
        self.f_raw = raw_estimate(float(velocity), float(self._velocity_prev), float(dt_s),
                                  self.gain_lambda, float(applied_u_prev))
        self._velocity_prev = velocity
        self.f_hat = self._filter.update(self.f_raw, dt_s)
        return self.f_hat


def make_filter(kind: str, time_constant_s: float, order: int, window_s: float, dt_s: float):
    if kind == 'lowpass':
        return LowPassFilter(time_constant_s, order)
    if kind == 'algebraic':
        return ParabolicWindowFilter(window_s, dt_s)
    if kind == 'raw':
        return PassThrough()
    raise ValueError(f'unknown estimator {kind!r}; valid: {", ".join(ESTIMATORS)}')
