"""Stability margin of the model-free loop with its estimator (docs/paper.md, "Discrete time").

Linearised about hover, one horizontal axis is a chain: the commanded acceleration u
becomes a desired pitch u/g; the attitude PID (as ``fmfc_ros.control.attitude`` runs it,
sampled every T) commands a torque; the rotors deliver it through the motor lag; the
pitch accelerates the vehicle, x'' = kappa g theta. The vertical axis is thrust through
the motor lag, z'' = kappa u1 / m. kappa = 1 is the nominal plant; kappa scales the true
input gain against the controller's lambda. The plant is discretised exactly (zero-order
hold over T), the controllers are the discrete laws of this package, and the loop is
stable when the spectral radius of the closed-loop map is below 1.

``gain_margin`` is the largest kappa that keeps the loop stable: a margin above 1 means
the nominal loop is stable, and by how much the true input gain may exceed the assumed
one. This is what decides the estimator: with the raw estimate (F_hat = F_raw) the
model-free law integrates the acceleration error with gain 1 / (lambda T) and the
horizontal loop is unstable; a low-pass of time constant tau brings the gain down to
about 1 / (lambda tau).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class AxisLoop:
    """Everything the linear model of one axis needs (SI units)."""

    period_s: float
    kp: float
    kd: float
    gain_lambda: float
    estimator: str                     # 'raw', 'lowpass' or 'algebraic'
    lowpass_time_constant_s: float
    lowpass_order: int
    algebraic_window_s: float
    #: The motors' lag, the slower (spinning down) of the two (the linear model has one).
    motor_time_constant_s: float
    # Horizontal axes: the attitude loop and the vehicle (the roll axis's values).
    inertia_kg_m2: float
    attitude_kp: float
    attitude_ki: float
    attitude_kd: float
    gravity_m_s2: float
    # Vertical axis.
    mass_kg: float


def _discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = a.shape[0], b.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    e = expm(block * dt)
    return e[:n, :n], e[:n, n:]


def _estimator_weights(loop: AxisLoop) -> tuple[str, np.ndarray | float, int]:
    if loop.estimator == 'raw':
        return 'raw', 0.0, 0
    if loop.estimator == 'lowpass':
        beta = 1.0 - math.exp(-loop.period_s / loop.lowpass_time_constant_s)
        return 'lowpass', beta, loop.lowpass_order
    if loop.estimator == 'algebraic':
        n = int(round(loop.algebraic_window_s / loop.period_s))
        t = n * loop.period_s
        prim = [t * (j * loop.period_s) ** 2 / 2 - (j * loop.period_s) ** 3 / 3 for j in range(n + 1)]
        w = np.diff(prim)
        return 'algebraic', w / w.sum(), n
    raise ValueError(f'unknown estimator {loop.estimator!r}')


def closed_loop_matrix(loop: AxisLoop, axis: str, kappa: float = 1.0) -> np.ndarray:
    """The map from the loop's state at step k to step k+1.

    Horizontal state: x, v, theta, q, torque (plant), integral of the pitch error,
    v_{k-1}, u_{k-1}, estimator memory. Vertical: z, v, thrust, v_{k-1}, u_{k-1},
    estimator memory.
    """
    t = loop.period_s
    tau_m = loop.motor_time_constant_s
    if axis == 'horizontal':
        a = np.zeros((5, 5))
        a[0, 1] = 1.0
        a[1, 2] = kappa * loop.gravity_m_s2
        a[2, 3] = 1.0
        a[3, 4] = 1.0 / loop.inertia_kg_m2
        a[4, 4] = -1.0 / tau_m
        b = np.zeros((5, 1))
        b[4, 0] = 1.0 / tau_m
        n_plant = 5
    elif axis == 'vertical':
        a = np.zeros((3, 3))
        a[0, 1] = 1.0
        a[1, 2] = kappa / loop.mass_kg
        a[2, 2] = -1.0 / tau_m
        b = np.zeros((3, 1))
        b[2, 0] = 1.0 / tau_m
        n_plant = 3
    else:
        raise ValueError(f'axis must be horizontal or vertical, got {axis!r}')
    ad, bd = _discretise(a, b, t)
    kind, weights, memory = _estimator_weights(loop)

    # Index layout of the closed-loop state.
    i_att = n_plant if axis == 'horizontal' else None        # pitch-error integral
    i_vprev = n_plant + (1 if axis == 'horizontal' else 0)
    i_uprev = i_vprev + 1
    i_mem = i_uprev + 1
    n_mem = memory if kind == 'lowpass' else (memory - 1 if kind == 'algebraic' else 0)
    size = i_mem + max(n_mem, 0)

    # Express each quantity at step k as a row vector over the state at step k, then
    # build the next state. F_raw_k = (v_k - v_{k-1}) / T - lambda u_{k-1}.
    def unit(i: int) -> np.ndarray:
        r = np.zeros(size)
        r[i] = 1.0
        return r

    f_raw = (unit(1) - unit(i_vprev)) / t - loop.gain_lambda * unit(i_uprev)
    new_mem: list[np.ndarray] = []
    if kind == 'raw':
        f_hat = f_raw
    elif kind == 'lowpass':
        x_in = f_raw
        for s in range(memory):
            stage = unit(i_mem + s) + weights * (x_in - unit(i_mem + s))
            new_mem.append(stage)
            x_in = stage
        f_hat = x_in
    else:  # algebraic: FIR over the last n raw estimates (oldest first), memory holds n-1
        history = [unit(i_mem + s) for s in range(n_mem)] + [f_raw]
        f_hat = sum(w * h for w, h in zip(weights, history))
        new_mem = history[1:]
    u = -(f_hat + loop.kp * unit(0) + loop.kd * unit(1)) / loop.gain_lambda

    m = np.zeros((size, size))
    if axis == 'horizontal':
        pitch_error = u / loop.gravity_m_s2 - unit(2)
        integral = unit(i_att) + pitch_error * t
        torque_cmd = (loop.attitude_kp * pitch_error + loop.attitude_ki * integral
                      - loop.attitude_kd * unit(3))
        m[:n_plant] = ad @ np.eye(size)[:n_plant] + bd @ torque_cmd[None, :]
        m[i_att] = integral
    else:
        m[:n_plant] = ad @ np.eye(size)[:n_plant] + bd @ u[None, :]
    m[i_vprev] = unit(1)
    m[i_uprev] = u
    for s, row in enumerate(new_mem):
        m[i_mem + s] = row
    return m


def spectral_radius(loop: AxisLoop, axis: str, kappa: float = 1.0) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(loop, axis, kappa)))))


def gain_margin(loop: AxisLoop, axis: str, kappa_max: float = 100.0, tol: float = 1e-4) -> float:
    """Largest input-gain factor kappa >= 1 up to which the loop stays stable.

    0 when the nominal loop (kappa = 1) is already unstable; ``kappa_max`` when no
    instability is found below it.
    """
    if spectral_radius(loop, axis, 1.0) >= 1.0:
        return 0.0
    lo, hi = 1.0, 2.0
    while spectral_radius(loop, axis, hi) < 1.0:
        lo, hi = hi, 2.0 * hi
        if hi > kappa_max:
            return kappa_max
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        if spectral_radius(loop, axis, mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def configured_loops(position: dict, attitude: dict) -> tuple[AxisLoop, AxisLoop]:
    """(horizontal, vertical) loops from the position and attitude controllers' parameters
    (the flat ``name: value`` dictionaries the nodes are given), with iPD's gains."""
    common = dict(period_s=1.0 / position['loop.control_rate_hz'],
                  estimator=position['model_free.estimator'],
                  lowpass_order=position['model_free.lowpass_order'],
                  motor_time_constant_s=position['vehicle.motor_time_constant_down_s'],
                  attitude_kp=attitude['attitude.kp'][1],
                  attitude_ki=attitude['attitude.ki'][1],
                  attitude_kd=attitude['attitude.kd'][1],
                  inertia_kg_m2=position['vehicle.inertia_kg_m2'][1],
                  gravity_m_s2=position['world.gravity_m_s2'],
                  mass_kg=position['vehicle.mass_kg'])

    def axis(i: int) -> dict:
        return dict(kp=position['ipd.kp'][i], kd=position['ipd.kd'][i],
                    gain_lambda=position['model_free.lambda'][i],
                    lowpass_time_constant_s=position['model_free.lowpass_time_constant_s'][i],
                    algebraic_window_s=position['model_free.algebraic_window_s'][i])

    return AxisLoop(**axis(0), **common), AxisLoop(**axis(2), **common)


def scheduled_radii(loop: AxisLoop, axis: str, gains, samples: int = 21
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Spectral radius of the loop frozen at each gain pair a scheduler can choose.

    ``gains(e_n, de_n)`` -> (kp, kd) is evaluated on a ``samples`` x ``samples`` grid of
    normalised inputs in [-1, 1]^2; returns (grid, radii) with ``radii[i, j]`` at
    e_n = grid[i], de_n = grid[j]. All radii below 1 says every gain pair the scheduler can
    pick is a stable linear loop (necessary, not sufficient, for the scheduled loop); a
    radius above 1 says the scheduler can reach an unstable one, and where.
    """
    from dataclasses import replace
    grid = np.linspace(-1.0, 1.0, samples)
    radii = np.array([[spectral_radius(replace(loop, kp=kp, kd=kd), axis)
                       for kp, kd in (gains(e, de) for de in grid)] for e in grid])
    return grid, radii
