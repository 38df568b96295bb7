"""The tuning grids: the sweep behind FiPD's default fuzzy scaling factors (the paper's
"hit and trial"), and the same budget and protocol for the two baselines.

Every controller gets 36 candidates per axis group (horizontal x, y together; vertical
z), flown on the square in the four scenarios of Table 5 plus a stress case (a 0.5 kg
payload, the end of the payload sweep); the objective is the summed ISE, a candidate that
leaves the safety limits in any case is disqualified; the vertical axis is tuned first
(it dominates ISE), then the horizontal axes with it. The held-out check flies the result
on trajectories the grid never saw (circle, helix).

- ``fipd`` and ``fuzzy_pid`` (the same kind of fuzzy scheduler): the error and error-rate
  scales that normalise the scheduler's inputs and a gain factor g on its outputs
  (3 x 4 x 3). The outputs are anchored so that at zero error the scheduler gives iPD's
  Table 4 gains (``kp_scale = g * kp_ipd / c(PS)``, ``kd_scale = g * kd_ipd / c(PL)``, c the
  centroids of Table 1's and Table 2's ZE/ZE cells); the Fuzzy PID's integral gain scales
  with g too. FiPD's defaults are its best candidate with g = 1 (equal nominal gains with
  iPD); a first grid tuned on the nominal and wind runs alone chose a vertical error-rate
  scale of 0.25 m/s that made the payload runs diverge, the trap of tuning on too narrow a
  set.
- ``ipd``: factors on Table 4's kp and kd (6 x 6).
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from fmfc_ros.control.fuzzy import FuzzyGainScheduler, FuzzyScaling
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.batch import run_specs

ERROR_SCALES_M = (0.25, 0.5, 1.0)
RATE_SCALES_M_S = {'vertical': (0.5, 1.0, 2.0, 4.0), 'horizontal': (0.25, 0.5, 1.0, 2.0)}
GAIN_FACTORS = (0.75, 1.0, 1.5)
#: iPD's grid: factors on Table 4's kp and on its kd, per axis group (6 x 6 = 36, as above).
IPD_KP_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
IPD_KD_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
TUNED_CONTROLLERS = ('fipd', 'ipd', 'fuzzy_pid')
# (scenario, sim_node overrides): Table 5's four, and a heavier payload as a stress case.
TUNING_CASES = (('nominal', {}), ('parameter_uncertainty', {}), ('payload', {}), ('wind', {}),
                ('payload', {'scenarios.payload.payload_kg': 0.5}))
GROUPS = {'vertical': (2,), 'horizontal': (0, 1)}


def zero_error_centroids() -> tuple[float, float]:
    """(kp, kd) of the unscaled scheduler at e = e' = 0: the centroids of PS and PL."""
    return FuzzyGainScheduler(FuzzyScaling(1.0, 1.0, 1.0, 1.0)).normalized_gains(0.0, 0.0)


@dataclass(frozen=True)
class Candidate:
    """A fuzzy-scheduler candidate (``fipd`` or ``fuzzy_pid``) on one axis group."""

    group: str
    error_scale_m: float
    rate_scale_m_s: float
    gain_factor: float
    controller: str = 'fipd'

    def overrides(self, base: dict[str, Any]) -> dict[str, Any]:
        """<controller>.* values with this candidate on its axes and ``base`` elsewhere."""
        c = self.controller
        kp0, kd0 = zero_error_centroids()
        keys = ('error_scale_m', 'error_rate_scale_m_s', 'kp_scale', 'kd_scale') + (
            ('ki',) if c == 'fuzzy_pid' else ())
        values = {k: list(base[f'{c}.{k}']) for k in keys}
        for axis in GROUPS[self.group]:
            values['error_scale_m'][axis] = self.error_scale_m
            values['error_rate_scale_m_s'][axis] = self.rate_scale_m_s
            values['kp_scale'][axis] = self.gain_factor * base['ipd.kp'][axis] / kp0
            values['kd_scale'][axis] = self.gain_factor * base['ipd.kd'][axis] / kd0
            if c == 'fuzzy_pid':
                values['ki'][axis] = self.gain_factor * default_position_parameters()['fuzzy_pid.ki'][axis]
        return {f'{c}.{k}': v for k, v in values.items()}

    def describe(self) -> dict[str, float]:
        return {'error_scale_m': self.error_scale_m, 'rate_scale_m_s': self.rate_scale_m_s,
                'gain_factor': self.gain_factor}


@dataclass(frozen=True)
class GainCandidate:
    """An iPD candidate: factors on Table 4's kp and kd on one axis group."""

    group: str
    kp_factor: float
    kd_factor: float
    controller: str = 'ipd'

    def overrides(self, base: dict[str, Any]) -> dict[str, Any]:
        table4 = default_position_parameters()
        kp, kd = list(base['ipd.kp']), list(base['ipd.kd'])
        for axis in GROUPS[self.group]:
            kp[axis] = self.kp_factor * table4['ipd.kp'][axis]
            kd[axis] = self.kd_factor * table4['ipd.kd'][axis]
        return {'ipd.kp': kp, 'ipd.kd': kd}

    def describe(self) -> dict[str, float]:
        return {'kp_factor': self.kp_factor, 'kd_factor': self.kd_factor}


@functools.lru_cache(maxsize=None)
def default_position_parameters(vehicle: str | None = None) -> dict[str, Any]:
    """The position controller's default parameters (config/controllers.yaml, for the
    airframe ``vehicle``); read once, never modified."""
    return node_parameters(RunSpec(vehicle=vehicle))['position_controller']


def candidates(group: str, controller: str = 'fipd') -> list:
    if controller == 'ipd':
        return [GainCandidate(group, p, d) for p, d in
                itertools.product(IPD_KP_FACTORS, IPD_KD_FACTORS)]
    return [Candidate(group, e, r, g, controller) for e, r, g in
            itertools.product(ERROR_SCALES_M, RATE_SCALES_M_S[group], GAIN_FACTORS)]


def tuning_specs(group: str, duration_s: float | None = None,
                 base_overrides: dict[str, Any] | None = None, controller: str = 'fipd',
                 vehicle: str | None = None) -> tuple[list, list[RunSpec]]:
    base = {**default_position_parameters(vehicle), **(base_overrides or {})}
    cands = candidates(group, controller)
    specs = [RunSpec(controller=controller, scenario=scenario, duration_s=duration_s,
                     overrides={'position_controller': {**(base_overrides or {}),
                                                        **c.overrides(base)},
                                'sim_node': sim}, vehicle=vehicle)
             for c in cands for scenario, sim in TUNING_CASES]
    return cands, specs


def run_tuning(group: str, scheduler: str | None = None, jobs: int | None = None,
               duration_s: float | None = None, progress=None,
               base_overrides: dict[str, Any] | None = None,
               controller: str = 'fipd', vehicle: str | None = None) -> list[dict[str, Any]]:
    """One row per candidate: summed ISE and ISCI over the tuning cases."""
    cands, specs = tuning_specs(group, duration_s=duration_s, base_overrides=base_overrides,
                                controller=controller, vehicle=vehicle)
    per = len(TUNING_CASES)
    results = run_specs(specs, scheduler=scheduler, jobs=jobs,
                        on_done=(lambda i, r: progress.finished(f'{controller} {group} {i // per}'))
                        if progress else None)
    base = {**default_position_parameters(vehicle), **(base_overrides or {})}
    rows = []
    for i, c in enumerate(cands):
        block = results[i * per:(i + 1) * per]
        # A case that left the safety limits (sim_node/safety.py) ended early with a small,
        # meaningless ISE: the candidate is disqualified (ISE inf).
        ended = sum(1 for r in block if r.get('end_reason'))
        rows.append({'controller': controller, 'group': group, **c.describe(),
                     'ise': math.inf if ended else sum(r['ise'] for r in block),
                     'ended_early': ended, 'isci': sum(r['isci'] for r in block),
                     'max_error_m': max(max(r['max_abs_error_m']) for r in block),
                     'ise_by_case': [r['ise'] for r in block],
                     'overrides': {**(base_overrides or {}), **c.overrides(base)}})
    return rows


# The defaults keep FiPD's zero-error gains at Table 4's (g = 1), so that FiPD and iPD
# are compared at equal nominal gains: a larger g lowers the ISE of both controllers (the
# report's control experiment flies iPD with the same factor), which says nothing about
# the fuzzy adaptation. The grid still shows g != 1 for information.
ANCHOR_GAIN = 1.0


def best(rows: Sequence[dict[str, Any]], anchored: bool = True) -> dict[str, Any]:
    """The lowest summed ISE; ``anchored``: among FiPD's candidates with g = 1 (its
    defaults: equal nominal gains with iPD)."""
    pool = [r for r in rows if not anchored or r.get('gain_factor') == ANCHOR_GAIN]
    return min(pool, key=lambda r: r['ise'])


def tuning_run_count(controllers: Sequence[str] = ('fipd',)) -> int:
    """Engine runs ``run_full_tuning`` makes (its progress total)."""
    return sum(len(candidates(g, c)) for c in controllers for g in GROUPS) * len(TUNING_CASES)


def run_full_tuning(scheduler: str | None = None, jobs: int | None = None,
                    duration_s: float | None = None, progress=None,
                    controller: str = 'fipd', anchored: bool | None = None,
                    vehicle: str | None = None) -> list[dict[str, Any]]:
    """Vertical first, then horizontal with the best vertical candidate (FiPD: anchored
    to g = 1 by default; the baselines: the best of all)."""
    anchored = (controller == 'fipd') if anchored is None else anchored
    vertical = run_tuning('vertical', scheduler, jobs, duration_s, progress, controller=controller,
                          vehicle=vehicle)
    chosen = best(vertical, anchored)['overrides']
    horizontal = run_tuning('horizontal', scheduler, jobs, duration_s, progress,
                            base_overrides=chosen, controller=controller, vehicle=vehicle)
    return vertical + horizontal


def tuned_overrides(rows: Sequence[dict[str, Any]], anchored: bool = False) -> dict[str, Any]:
    """The position controller's overrides of the tuning's result (its best horizontal
    candidate, which carries the chosen vertical one)."""
    return best([r for r in rows if r['group'] == 'horizontal'], anchored)['overrides']


_COLUMNS = {'error_scale_m': 'error scale (m)', 'rate_scale_m_s': 'error-rate scale (m/s)',
            'gain_factor': 'output gain factor', 'kp_factor': 'kp factor', 'kd_factor': 'kd factor'}


def tuning_markdown(rows: Sequence[dict[str, Any]], top: int = 8) -> str:
    ranked = sorted(rows, key=lambda r: r['ise'])
    knobs = [k for k in _COLUMNS if k in ranked[0]]
    lines = ['| rank | ' + ' | '.join(_COLUMNS[k] for k in knobs) + ' | '
             f'ISE, sum of {len(TUNING_CASES)} cases (m^2 s) | ISCI (N^2 s) | max error (m) |',
             '|---|' + '---|' * len(knobs) + '---|---|---|']

    def row(rank: str, r: dict) -> str:
        return (f'| {rank} | ' + ' | '.join(f'{r[k]:g}' for k in knobs) +
                f" | {r['ise']:.4f} | {r['isci']:.0f} | {r['max_error_m']:.3f} |")
    for i, r in enumerate(ranked[:top], 1):
        lines.append(row(str(i), r))
    lines.append(row(f'{len(ranked)} (worst)', ranked[-1]))
    crashed = sum(1 for r in rows if r.get('ended_early'))
    if crashed:
        lines.append(f'\n{crashed} of {len(rows)} candidates left the safety limits in some case '
                     '(ISE inf: disqualified).')
    return '\n'.join(lines)


# The candidate a first grid, tuned on the nominal and wind runs alone, chose for z.
NARROW_CANDIDATE = Candidate('vertical', error_scale_m=0.25, rate_scale_m_s=0.25, gain_factor=1.0)
TRAP_PAYLOADS_KG = (0.3, 0.5)


def narrow_tuning_trap() -> dict[str, Any]:
    """Measure why the tuning set includes a heavy payload: the narrow candidate against the
    defaults on the square with payloads (ISE, largest vertical kp, and the share of the run
    spent where the frozen vertical loop is unstable), and that unstable region itself
    (``stability.scheduled_radii`` over every gain pair the scheduler can choose)."""
    from dataclasses import replace

    from fmfc_ros.control.stability import configured_loops, scheduled_radii
    from fmfc_ros.engine.flight import simulate
    params = node_parameters(RunSpec())
    base = params['position_controller']

    _, vertical = configured_loops(base, params['attitude_controller'])
    z = FuzzyGainScheduler(FuzzyScaling(1.0, 1.0, base['fipd.kp_scale'][2],
                                        base['fipd.kd_scale'][2]))
    radius, unstable_rate_n = {}, {}
    for kg in (0.0, *TRAP_PAYLOADS_KG):
        grid, radii = scheduled_radii(replace(vertical, mass_kg=base['vehicle.mass_kg'] + kg),
                                      'vertical', z.gains)
        radius[kg] = float(radii.max())
        unstable = np.nonzero(radii >= 1.0)[1]
        unstable_rate_n[kg] = float(np.abs(grid[unstable]).min()) if unstable.size else None

    variants = {'narrow': (NARROW_CANDIDATE.overrides(base), NARROW_CANDIDATE.rate_scale_m_s),
                'defaults': ({}, base['fipd.error_rate_scale_m_s'][2])}
    runs: dict[str, dict[float, dict[str, float]]] = {}
    for name, (pos, rate_scale) in variants.items():
        runs[name] = {}
        for kg in TRAP_PAYLOADS_KG:
            result = simulate(RunSpec(controller='fipd', scenario='payload', record=True,
                                      overrides={'position_controller': pos,
                                                 'sim_node': {'scenarios.payload.payload_kg': kg}}))
            s = result.series
            rate_m_s = np.gradient(s['z_ref_m'] - s['z_m'], s['t_s'])   # true vertical e'
            threshold = unstable_rate_n[kg]
            share = (float(np.mean(np.abs(rate_m_s) / rate_scale >= threshold))
                     if threshold is not None else 0.0)
            runs[name][kg] = {'ise': result.metrics.ise, 'kp_z_max': float(np.nanmax(s['kp_z'])),
                              'unstable_share': share, 'end_reason': result.end_reason}
    return {'runs': runs, 'radius': radius, 'unstable_rate_n': unstable_rate_n,
            'rate_scale_m_s': {name: v[1] for name, v in variants.items()},
            'mass_kg': base['vehicle.mass_kg'], 'kp_zero_error': z.gains(0.0, 0.0)[0],
            'kp_max': float(max(z.gains(e, de)[0] for e in grid for de in grid))}
