"""Mamdani fuzzy gain scheduler of the FiPD and fuzzy PID controllers (paper Sec. 4.2).

One scheduler per axis maps the tracking error e and its rate e' to the PD gains kp, kd:

- inputs, normalised and saturated: e_n = clip(e / error_scale, -1, 1), likewise e'_n;
  five triangular sets NL NS ZE PS PL on [-1, 1], peaks -1, -0.5, 0, 0.5, 1, each
  triangle's feet at its neighbours' peaks (Figure 4);
- outputs kp, kd: seven triangular sets PVS PS PMS PM PML PL PVL on [0.1, 5], peaks
  evenly spaced, feet at the neighbours' peaks, half triangles at the ends (Figure 5);
- the 25 rules of Tables 1 (kp) and 2 (kd), rows e', columns e, transcribed exactly;
- AND = min, implication = min, aggregation = max, centroid defuzzification;
- kp = kp_scale * kp_fuzzy, kd = kd_scale * kd_fuzzy.

Why a closed form: the controller evaluates this 3 times per 10 ms step, and the usual
implementation (``skfuzzy.control``) samples the output universe and takes ~25 ms per
evaluation. The aggregated output membership y -> max_k min(w_k, tri_k(y)) is piecewise
linear, so its centroid is exact from its breakpoints alone: the vertices of the
triangles, the points where a triangle's edge reaches a clipping level, and the crossings
of two triangles' edges. Integrating area and first moment on each linear piece gives the
continuous centroid in a few microseconds, with no sampling error.

``ReferenceFuzzyScheduler`` (``skfuzzy.control``) and ``mamdani_with_skfuzzy_functions``
(skfuzzy's lower-level functions) compute the same system by sampling; the tests pin
the fast path to both, and ``benchmarks/bench_fuzzy.py`` measures the speed-up.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
from numba import njit

from fmfc_ros.model.scalar import py_max, py_min

INPUT_SETS: tuple[str, ...] = ('NL', 'NS', 'ZE', 'PS', 'PL')
OUTPUT_SETS: tuple[str, ...] = ('PVS', 'PS', 'PMS', 'PM', 'PML', 'PL', 'PVL')
INPUT_UNIVERSE: tuple[float, float] = (-1.0, 1.0)
OUTPUT_UNIVERSE: tuple[float, float] = (0.1, 5.0)

# Table 1, rules for kp: rows e' = NL..PL, columns e = NL..PL.
KP_RULES: tuple[tuple[str, ...], ...] = (
    ('PVL', 'PVL', 'PVL', 'PVL', 'PVL'),
    ('PML', 'PML', 'PML', 'PL', 'PVL'),
    ('PVS', 'PVS', 'PS', 'PMS', 'PMS'),
    ('PML', 'PML', 'PML', 'PL', 'PVL'),
    ('PVL', 'PVL', 'PVL', 'PVL', 'PVL'),
)

# Table 2, rules for kd: rows e' = NL..PL, columns e = NL..PL.
KD_RULES: tuple[tuple[str, ...], ...] = (
    ('PVS', 'PML', 'PM', 'PL', 'PVL'),
    ('PMS', 'PML', 'PL', 'PVL', 'PVL'),
    ('PM', 'PL', 'PL', 'PVL', 'PVL'),
    ('PML', 'PVL', 'PVL', 'PVL', 'PVL'),
    ('PVL', 'PVL', 'PVL', 'PVL', 'PVL'),
)


def _partition(low: float, high: float, count: int) -> np.ndarray:
    """Triangles (a, b, c) with evenly spaced peaks b, feet at the neighbours' peaks.

    The end sets are half triangles (a == b at the low end, b == c at the high end), so
    the memberships sum to 1 everywhere on [low, high].
    """
    peaks = np.linspace(low, high, count)
    tri = np.empty((count, 3))
    tri[:, 1] = peaks
    tri[:, 0] = np.concatenate(([peaks[0]], peaks[:-1]))
    tri[:, 2] = np.concatenate((peaks[1:], [peaks[-1]]))
    tri.setflags(write=False)
    return tri


# (a, b, c) of each set, in the order of INPUT_SETS / OUTPUT_SETS.
INPUT_TRIANGLES: np.ndarray = _partition(*INPUT_UNIVERSE, len(INPUT_SETS))
OUTPUT_TRIANGLES: np.ndarray = _partition(*OUTPUT_UNIVERSE, len(OUTPUT_SETS))


def _rule_indices(table: tuple[tuple[str, ...], ...]) -> np.ndarray:
    """A rule table as output-set indices, [e' row, e column]."""
    out = np.array([[OUTPUT_SETS.index(name) for name in row] for row in table], np.int64)
    out.setflags(write=False)
    return out


_KP_RULE_INDEX = _rule_indices(KP_RULES)
_KD_RULE_INDEX = _rule_indices(KD_RULES)


@dataclass(frozen=True)
class FuzzyScaling:
    """Per-axis scaling: the error (rate) that saturates an input, and the gain units.

    e_n = clip(e / error_scale, -1, 1), e'_n = clip(e' / error_rate_scale, -1, 1);
    kp = kp_scale * kp_fuzzy, kd = kd_scale * kd_fuzzy. The paper leaves these to "hit
    and trial"; they live in config.
    """

    error_scale: float
    error_rate_scale: float
    kp_scale: float
    kd_scale: float

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(
                    f'FuzzyScaling.{field.name} = {value!r} is not a number') from None
            if not (math.isfinite(number) and number > 0.0):
                raise ValueError(f'FuzzyScaling.{field.name} = {value!r} must be finite and > 0')
            object.__setattr__(self, field.name, number)


UNIT_SCALING = FuzzyScaling(1.0, 1.0, 1.0, 1.0)


def _normalised_inputs(scaling: FuzzyScaling, error: float,
                       error_rate: float) -> tuple[float, float]:
    """Validate the crisp inputs and map them onto the input universe."""
    if not (math.isfinite(error) and math.isfinite(error_rate)):
        raise ValueError(f'fuzzy gain scheduler: error and error rate must be finite, '
                         f'got error={error!r}, error_rate={error_rate!r}')
    e_n = min(max(error / scaling.error_scale, -1.0), 1.0)
    de_n = min(max(error_rate / scaling.error_rate_scale, -1.0), 1.0)
    return e_n, de_n


def _checked_normalised(e_n: float, de_n: float) -> tuple[float, float]:
    """Validate already normalised inputs and saturate them to the input universe."""
    if not (math.isfinite(e_n) and math.isfinite(de_n)):
        raise ValueError(f'fuzzy gain scheduler: normalised inputs must be finite, '
                         f'got e_n={e_n!r}, de_n={de_n!r}')
    return min(max(e_n, -1.0), 1.0), min(max(de_n, -1.0), 1.0)


# -- fast path ----------------------------------------------------------------------------

@njit(cache=True)
def _tri(y, a, b, c):
    """Triangular membership with skfuzzy.trimf's conventions (1 at the peak, a == b allowed)."""
    if y == b:
        return 1.0
    if a < y and y < b:
        return (y - a) / (b - a)
    if b < y and y < c:
        return (c - y) / (c - b)
    return 0.0


@njit(cache=True)
def _clipped_centroid(cuts, sets, low, high):
    """Exact centroid of y -> max_k min(cuts[k], tri_k(y)) on [low, high] (see
    ``_clipped_centroid_in``), with scratch of its own."""
    n_sets = sets.shape[0]
    edges = 2 * n_sets
    fbuf = np.empty(2 * edges + 2 + 3 * n_sets + n_sets * edges + edges * edges)
    ibuf = np.empty(n_sets, np.int64)
    return _clipped_centroid_in(cuts, sets, low, high, fbuf, ibuf)


@njit(cache=True)
def _clipped_centroid_in(cuts, sets, low, high, fbuf, ibuf):
    """Exact centroid of y -> max_k min(cuts[k], tri_k(y)) on [low, high].

    The function is linear between its breakpoints, so area and first moment are exact
    piece by piece. Extra breakpoints cost nothing, missing ones would: every candidate is
    added and those outside [low, high] are clamped onto its ends. ``fbuf``, ``ibuf``:
    scratch (slope, root, points; the active sets), so that a step allocates once.
    """
    n_sets = sets.shape[0]
    active = ibuf
    n_active = 0
    for k in range(n_sets):
        if cuts[k] > 0.0:
            active[n_active] = k
            n_active += 1
    if n_active == 0:
        return 0.5 * (low + high)

    # Edges of the active triangles as lines mu = slope * (y - root), on [start, end].
    n_edges = 0
    slope = fbuf[0:2 * n_active]
    root = fbuf[2 * n_active:4 * n_active]
    for ii in range(n_active):
        a = sets[active[ii], 0]
        b = sets[active[ii], 1]
        c = sets[active[ii], 2]
        if b > a:
            slope[n_edges] = 1.0 / (b - a)
            root[n_edges] = a
            n_edges += 1
        if c > b:
            slope[n_edges] = -1.0 / (c - b)
            root[n_edges] = c
            n_edges += 1

    # Only the points strictly inside (low, high) are sorted: every other candidate clamps
    # onto an end, which is in the set anyway (the same distinct points, fewer to sort).
    points = fbuf[4 * n_active:4 * n_active + 2 + 3 * n_active + n_active * n_edges
                  + n_edges * n_edges]
    n = 1
    for ii in range(n_active):
        for col in range(3):
            v = sets[active[ii], col]
            if low < v and v < high:
                points[n] = v
                n += 1
        # Where any active edge reaches this set's clipping level (its own kink, or its
        # plateau crossing another set's edge).
        level = cuts[active[ii]]
        for j in range(n_edges):
            v = root[j] + level / slope[j]
            if low < v and v < high:
                points[n] = v
                n += 1
    # Crossings of two edges.
    for i in range(n_edges):
        for j in range(i + 1, n_edges):
            if slope[i] != slope[j]:
                v = (slope[i] * root[i] - slope[j] * root[j]) / (slope[i] - slope[j])
                if low < v and v < high:
                    points[n] = v
                    n += 1
    points[1:n].sort()
    points[0] = low
    points[n] = high
    n += 1

    area = 0.0
    moment = 0.0
    y1 = points[0]
    m1 = 0.0
    for ii in range(n_active):
        k = active[ii]
        m1 = max(m1, min(cuts[k], _tri(y1, sets[k, 0], sets[k, 1], sets[k, 2])))
    for i in range(1, n):
        y2 = points[i]
        if y2 == y1:
            continue
        m2 = 0.0
        for ii in range(n_active):
            k = active[ii]
            m2 = max(m2, min(cuts[k], _tri(y2, sets[k, 0], sets[k, 1], sets[k, 2])))
        width = y2 - y1
        area += 0.5 * width * (m1 + m2)
        moment += width / 6.0 * (y1 * (2.0 * m1 + m2) + y2 * (m1 + 2.0 * m2))
        y1 = y2
        m1 = m2
    if area <= 0.0:
        return 0.5 * (low + high)
    return moment / area


@njit(cache=True)
def _mamdani_gains(e_n, de_n, in_sets, out_sets, kp_rules, kd_rules, out_low, out_high):
    """kp and kd (unscaled) for normalised inputs: min AND, min implication, max aggregation."""
    e_n = min(max(e_n, -1.0), 1.0)
    de_n = min(max(de_n, -1.0), 1.0)
    n_in = in_sets.shape[0]
    n_out = out_sets.shape[0]
    # One float and one int block for every array below (views: no allocation each).
    edges = 2 * n_out
    per = 2 * edges + 2 + 3 * n_out + n_out * edges + edges * edges
    fbuf = np.empty(2 * n_in + 2 * n_out + per)
    ibuf = np.empty(n_out, np.int64)
    mu_e = fbuf[0:n_in]
    mu_de = fbuf[n_in:2 * n_in]
    for i in range(n_in):
        mu_e[i] = _tri(e_n, in_sets[i, 0], in_sets[i, 1], in_sets[i, 2])
        mu_de[i] = _tri(de_n, in_sets[i, 0], in_sets[i, 1], in_sets[i, 2])
    kp_cuts = fbuf[2 * n_in:2 * n_in + n_out]
    kd_cuts = fbuf[2 * n_in + n_out:2 * n_in + 2 * n_out]
    kp_cuts[:] = 0.0
    kd_cuts[:] = 0.0
    work = fbuf[2 * n_in + 2 * n_out:]
    for i in range(n_in):          # rows: e'
        if mu_de[i] <= 0.0:
            continue
        for j in range(n_in):      # columns: e
            if mu_e[j] <= 0.0:
                continue
            w = min(mu_de[i], mu_e[j])
            kp_cuts[kp_rules[i, j]] = max(kp_cuts[kp_rules[i, j]], w)
            kd_cuts[kd_rules[i, j]] = max(kd_cuts[kd_rules[i, j]], w)
    kp = _clipped_centroid_in(kp_cuts, out_sets, out_low, out_high, work, ibuf)
    kd = _clipped_centroid_in(kd_cuts, out_sets, out_low, out_high, work, ibuf)
    return kp, kd


@njit(cache=True)
def scaled_gains(error, error_rate, error_scale, error_rate_scale, kp_scale, kd_scale, in_sets,
                 out_sets, kp_rules, kd_rules, out_low, out_high):
    """Scaled (kp, kd) for a finite tracking error and its rate (``FuzzyGainScheduler.gains``
    and the compiled loop): the inputs normalised and saturated, the Mamdani system, the
    outputs scaled."""
    e_n = py_min(py_max(error / error_scale, -1.0), 1.0)
    de_n = py_min(py_max(error_rate / error_rate_scale, -1.0), 1.0)
    kp, kd = _mamdani_gains(e_n, de_n, in_sets, out_sets, kp_rules, kd_rules, out_low, out_high)
    return kp_scale * kp, kd_scale * kd


class FuzzyGainScheduler:
    """The fast scheduler for the control loop: exact continuous centroid, compiled."""

    def __init__(self, scaling: FuzzyScaling) -> None:
        if not isinstance(scaling, FuzzyScaling):
            raise TypeError(f'scaling must be a FuzzyScaling, got {type(scaling).__name__}')
        self.scaling = scaling
        # Contiguous private copies: the kernel's argument types never change, so it
        # compiles (or loads from cache) once.
        self._in_sets = np.ascontiguousarray(INPUT_TRIANGLES, dtype=np.float64).copy()
        self._out_sets = np.ascontiguousarray(OUTPUT_TRIANGLES, dtype=np.float64).copy()
        self._kp_rules = np.ascontiguousarray(_KP_RULE_INDEX).copy()
        self._kd_rules = np.ascontiguousarray(_KD_RULE_INDEX).copy()
        self._out_low, self._out_high = OUTPUT_UNIVERSE

    def normalized_gains(self, e_n: float, de_n: float) -> tuple[float, float]:
        """Unscaled (kp, kd) in [0.1, 5] for inputs on the universe (saturated to it)."""
        e_n, de_n = _checked_normalised(float(e_n), float(de_n))
        return _mamdani_gains(e_n, de_n, self._in_sets, self._out_sets, self._kp_rules,
                              self._kd_rules, self._out_low, self._out_high)

    def gains(self, error: float, error_rate: float) -> tuple[float, float]:
        """Scaled (kp, kd) for a tracking error and its rate; ValueError if one is not finite."""
        s = self.scaling
        error, error_rate = float(error), float(error_rate)
        if not (math.isfinite(error) and math.isfinite(error_rate)):
            _normalised_inputs(s, error, error_rate)   # raises, naming them
        return scaled_gains(error, error_rate, s.error_scale, s.error_rate_scale, s.kp_scale,
                            s.kd_scale, self._in_sets, self._out_sets, self._kp_rules,
                            self._kd_rules, self._out_low, self._out_high)


# -- references (sampled universes, skfuzzy) ----------------------------------------------

def _universe(bounds: tuple[float, float], step: float) -> np.ndarray:
    """np.linspace over ``bounds`` with a spacing as close to ``step`` as fits."""
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f'universe step {step!r} must be finite and > 0')
    low, high = bounds
    return np.linspace(low, high, int(round((high - low) / step)) + 1)


class ReferenceFuzzyScheduler:
    """The same system built with ``skfuzzy.control`` as it is: the reference to check against.

    Slow (tens of milliseconds per evaluation); for tests and benchmarks, not the loop.
    min AND and max OR are passed explicitly (they are skfuzzy's defaults, np.fmin and
    np.fmax); min implication and max aggregation are what skfuzzy.control does for a
    Consequent (np.minimum of the cut in ``find_memberships``, ``accumulation_max``).
    The simulation runs with ``cache=False`` so that every call computes and memory
    does not grow over long runs.
    """

    def __init__(self, scaling: FuzzyScaling = UNIT_SCALING, input_step: float = 0.001,
                 output_step: float = 0.001) -> None:
        import skfuzzy
        from skfuzzy import control as ctrl

        self.scaling = scaling
        error = ctrl.Antecedent(_universe(INPUT_UNIVERSE, input_step), 'error')
        error_rate = ctrl.Antecedent(_universe(INPUT_UNIVERSE, input_step), 'error_rate')
        kp = ctrl.Consequent(_universe(OUTPUT_UNIVERSE, output_step), 'kp',
                             defuzzify_method='centroid')
        kd = ctrl.Consequent(_universe(OUTPUT_UNIVERSE, output_step), 'kd',
                             defuzzify_method='centroid')
        for var in (error, error_rate):
            for name, abc in zip(INPUT_SETS, INPUT_TRIANGLES):
                var[name] = skfuzzy.trimf(var.universe, list(abc))
        for var in (kp, kd):
            for name, abc in zip(OUTPUT_SETS, OUTPUT_TRIANGLES):
                var[name] = skfuzzy.trimf(var.universe, list(abc))
        rules = []
        for i, rate_set in enumerate(INPUT_SETS):
            for j, error_set in enumerate(INPUT_SETS):
                rules.append(ctrl.Rule(error[error_set] & error_rate[rate_set],
                                       (kp[KP_RULES[i][j]], kd[KD_RULES[i][j]]),
                                       and_func=np.fmin, or_func=np.fmax))
        self._simulation = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)

    def normalized_gains(self, e_n: float, de_n: float) -> tuple[float, float]:
        """Unscaled (kp, kd) for inputs on the universe (saturated to it)."""
        e_n, de_n = _checked_normalised(float(e_n), float(de_n))
        sim = self._simulation
        sim.input['error'] = e_n
        sim.input['error_rate'] = de_n
        with warnings.catch_warnings():
            # skfuzzy 0.5.0 calls np.maximum(a, b, out) positionally, deprecated in NumPy 2;
            # harmless, and one warning per evaluation would drown a test run.
            warnings.filterwarnings('ignore', 'Passing more than 2 positional arguments',
                                    DeprecationWarning)
            sim.compute()
        return float(sim.output['kp']), float(sim.output['kd'])

    def gains(self, error: float, error_rate: float) -> tuple[float, float]:
        """Scaled (kp, kd), as FuzzyGainScheduler.gains."""
        s = self.scaling
        kp, kd = self.normalized_gains(*_normalised_inputs(s, float(error), float(error_rate)))
        return s.kp_scale * kp, s.kd_scale * kd


@lru_cache(maxsize=4)
def _sampled_system(resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Input universe, its memberships, output universe, its memberships (built once)."""
    import skfuzzy

    x = _universe(INPUT_UNIVERSE, resolution)
    y = _universe(OUTPUT_UNIVERSE, resolution)
    x_mf = np.array([skfuzzy.trimf(x, list(abc)) for abc in INPUT_TRIANGLES])
    y_mf = np.array([skfuzzy.trimf(y, list(abc)) for abc in OUTPUT_TRIANGLES])
    return x, x_mf, y, y_mf


def mamdani_with_skfuzzy_functions(e_n: float, de_n: float,
                                   resolution: float = 0.001) -> tuple[float, float]:
    """Unscaled (kp, kd) from skfuzzy's lower-level functions: a second, independent reference.

    trimf memberships on sampled universes, interp_membership to fuzzify, np.fmin for
    AND and implication, np.fmax for aggregation, defuzz(..., 'centroid').
    """
    import skfuzzy

    e_n, de_n = _checked_normalised(float(e_n), float(de_n))
    x, x_mf, y, y_mf = _sampled_system(float(resolution))
    mu_e = [skfuzzy.interp_membership(x, mf, e_n) for mf in x_mf]
    mu_de = [skfuzzy.interp_membership(x, mf, de_n) for mf in x_mf]
    result = []
    for table in (KP_RULES, KD_RULES):
        aggregated = np.zeros_like(y)
        for i in range(len(INPUT_SETS)):
            for j in range(len(INPUT_SETS)):
                strength = np.fmin(mu_de[i], mu_e[j])
                implied = np.fmin(strength, y_mf[OUTPUT_SETS.index(table[i][j])])
                aggregated = np.fmax(aggregated, implied)
        result.append(float(skfuzzy.defuzz(y, aggregated, 'centroid')))
    return result[0], result[1]
