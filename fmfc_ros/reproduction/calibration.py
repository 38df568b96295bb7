"""Where the paper's numbers come from: one unknown fitted on one cell of Table 5, then
tested on the other eleven (``fmfc study calibrate``).

A candidate unknown is a one-parameter family of runs with a physical meaning:

- ``inner_loop_bandwidth``: the attitude PID's bandwidth scaled by b, i.e. kp b^2, kd b,
  ki b^3 (the closed loop's natural frequency times b at the same damping); b = 1 is this
  package's inner loop, smaller is slower (towards the paper's published one, mav_pid);
- ``paper_inner_loop_bandwidth``: the paper's own inner loop (mav_pid, Kamel et al.'s
  gains) with its bandwidth scaled by b the same way (b = 1: as published, slower than
  the paper's runs must have been);
- ``odometry_noise``: RotorS's odometry noise (config/sim.yaml's levels, the
  ``mav_generic_odometry_sensor`` of its Gazebo plugin) scaled by k, seed 0.

For each, a bracketing search on the engine finds the value at which FiPD's nominal ISE on
the square is the paper's 0.2653; the other eleven cells are then flown at that value and
compared with the paper's. No ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from fmfc_ros.engine.batch import run_specs
from fmfc_ros.engine.flight import simulate
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.reproduction.paper import CONTROLLERS, SCENARIOS, TABLE_5

#: The cell the unknown is fitted on.
FIT_CELL = ('nominal', 'fipd')
#: A predicted cell "fits" when its ISE is within this fraction of the paper's.
FIT_TOLERANCE = 0.20
#: The search stops once the fitted ISE is within this fraction of the target.
SEARCH_TOLERANCE = 0.002
SEARCH_STEPS = 30


@dataclass(frozen=True)
class Candidate:
    key: str
    description: str
    unit: str
    #: The bracket searched: at ``low`` and ``high`` the fitted cell's ISE lies on either
    #: side of the paper's.
    low: float
    high: float
    overrides: Callable[[float], dict[str, dict[str, Any]]]
    log_scale: bool = False


def _bandwidth_overrides(b: float) -> dict[str, dict[str, Any]]:
    return {'attitude_controller': {'attitude.bandwidth_scale': b}}


def _mav_pid_overrides(b: float) -> dict[str, dict[str, Any]]:
    return {'attitude_controller': {'controller_type': 'mav_pid', 'mav_pid.bandwidth_scale': b}}


_NOISE_LEVELS = ('_m', '_rad', '_m_s', '_rad_s')


def _noise_overrides(k: float) -> dict[str, dict[str, Any]]:
    base = node_parameters(RunSpec())['sim_node']
    levels = {n: [k * v for v in values] for n, values in base.items()
              if n.startswith('odometry_noise.') and n.endswith(_NOISE_LEVELS)}
    return {'sim_node': {'odometry_noise.enabled': True, 'odometry_noise.seed': 0, **levels}}


CANDIDATES = (
    Candidate('inner_loop_bandwidth', "the attitude PID's bandwidth scaled by b (kp b^2, kd b, "
              'ki b^3: the same damping)', '', 0.2, 1.0, _bandwidth_overrides, log_scale=True),
    Candidate('paper_inner_loop_bandwidth', "the paper's inner loop (mav_pid) with its "
              'bandwidth scaled by b (angle gains b^2, rate gains b, integral gains b^3)', '',
              1.0, 4.0, _mav_pid_overrides, log_scale=True),
    Candidate('odometry_noise', "RotorS's odometry noise (config/sim.yaml's levels) scaled by "
              'k, seed 0', '', 0.0, 4.0, _noise_overrides),
)


def _fit_run(candidate: Candidate, value: float, duration_s: float | None) -> dict[str, Any]:
    scenario, controller = FIT_CELL
    return simulate(RunSpec(controller=controller, scenario=scenario, duration_s=duration_s,
                            overrides=candidate.overrides(value))).summary().as_dict()


def _too_high(summary: dict[str, Any], target: float) -> bool:
    """The fitted cell is above the paper's (a run that left the safety limits counts as
    above: its ISE covers only part of the flight)."""
    return bool(summary.get('end_reason')) or summary['ise'] > target


def calibrate(candidate: Candidate, duration_s: float | None = None,
              steps: int = SEARCH_STEPS) -> dict[str, Any]:
    """Bisection between the bracket's ends for FiPD's nominal ISE = the paper's."""
    target = TABLE_5[FIT_CELL][0]
    lo, hi = candidate.low, candidate.high
    at_lo, at_hi = _fit_run(candidate, lo, duration_s), _fit_run(candidate, hi, duration_s)
    if _too_high(at_lo, target) == _too_high(at_hi, target):
        return {'candidate': candidate.key, 'value': None, 'runs': 2,
                'bracket': (lo, hi), 'bracket_ise': (at_lo['ise'], at_hi['ise'])}
    high_side_is_lo = _too_high(at_lo, target)
    best, runs = None, 2
    for _ in range(steps):
        mid = math.sqrt(lo * hi) if candidate.log_scale else 0.5 * (lo + hi)
        summary = _fit_run(candidate, mid, duration_s)
        runs += 1
        if not summary.get('end_reason') and (
                best is None or abs(summary['ise'] - target) < abs(best[1]['ise'] - target)):
            best = (mid, summary)
        if abs(summary['ise'] / target - 1.0) <= SEARCH_TOLERANCE and not summary.get('end_reason'):
            break
        if _too_high(summary, target) == high_side_is_lo:
            lo = mid
        else:
            hi = mid
    value, summary = best if best is not None else (None, None)
    return {'candidate': candidate.key, 'value': value, 'runs': runs,
            'fitted_ise': None if summary is None else summary['ise'],
            'bracket': (candidate.low, candidate.high)}


def predicted_table(candidate: Candidate, value: float, duration_s: float | None = None,
                    jobs: int | None = None, scheduler: str | None = None) -> list[dict[str, Any]]:
    """Table 5's twelve cells at ``value`` (the fitted one included), as table rows."""
    overrides = candidate.overrides(value)
    cells = [(s, c) for s in SCENARIOS for c in CONTROLLERS]
    results = run_specs([RunSpec(controller=c, scenario=s, duration_s=duration_s,
                                 overrides=overrides) for s, c in cells],
                        jobs=jobs, scheduler=scheduler)
    return [{**r, 'trajectory': 'square', 'scenario': s, 'controller': c,
             'overrides': overrides, 'paper_ise': TABLE_5[(s, c)][0],
             'ratio': r['ise'] / TABLE_5[(s, c)][0]}
            for (s, c), r in zip(cells, results)]


def fits(rows: Sequence[dict[str, Any]]) -> tuple[int, int]:
    """(predicted cells within FIT_TOLERANCE of the paper's ISE and within the safety
    limits, predicted cells): the fitted cell is not a prediction."""
    predicted = [r for r in rows if (r['scenario'], r['controller']) != FIT_CELL]
    good = [r for r in predicted if not r.get('end_reason')
            and abs(r['ratio'] - 1.0) <= FIT_TOLERANCE]
    return len(good), len(predicted)


def log_error(rows: Sequence[dict[str, Any]]) -> float:
    """Mean |ln(ours / paper)| over the predicted cells (a tie-break between candidates)."""
    predicted = [r for r in rows if (r['scenario'], r['controller']) != FIT_CELL]
    return sum(abs(math.log(r['ratio'])) for r in predicted) / len(predicted)


def run_calibration(duration_s: float | None = None, jobs: int | None = None,
                    scheduler: str | None = None) -> list[dict[str, Any]]:
    """Every candidate: its fit and, where it fits, its predicted table."""
    out = []
    for candidate in CANDIDATES:
        fit = calibrate(candidate, duration_s)
        rows = ([] if fit['value'] is None else
                predicted_table(candidate, fit['value'], duration_s, jobs, scheduler))
        rise = None if fit['value'] is None else rise_time_s(candidate, fit['value'])
        # The family's roll step across the bracket (None: the inner loop is not the unknown).
        rises = {v: rise_time_s(candidate, v) for v in (candidate.low, 1.0, candidate.high)}
        out.append({**fit, 'description': candidate.description, 'rows': rows,
                    'rise_time_s': rise,
                    'rise_times_s': {f'{v:g}': r for v, r in rises.items() if r is not None}})
    return out


def best_candidate(calibrations: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """Most predicted cells within the tolerance; ties to the smaller mean log error."""
    fitted = [c for c in calibrations if c['rows']]
    if not fitted:
        return None
    return max(fitted, key=lambda c: (fits(c['rows'])[0], -log_error(c['rows'])))


def rise_time_s(candidate: Candidate, value: float) -> float | None:
    """The 10-degree roll step's rise time (s) of the inner loop at ``value`` (None for a
    candidate that leaves the inner loop as it is)."""
    from fmfc_ros.engine.step_response import attitude_step_response
    changes = candidate.overrides(value).get('attitude_controller')
    if changes is None:
        return None
    params = {**node_parameters(RunSpec())['attitude_controller'], **changes}
    return attitude_step_response(params, params['controller_type'])['rise_time_s']


def candidate(key: str) -> Candidate:
    return next(c for c in CANDIDATES if c.key == key)


def _margin_gap(rows) -> float:
    """Mean distance of FiPD's ISE margin over iPD from the paper's, over the scenarios."""
    from fmfc_ros.reproduction.findings import fipd_margins
    margins = fipd_margins(rows, SCENARIOS).values()
    return sum(abs(o - p) for o, p in margins) / len(margins)


def _ratio_gap(rows) -> float:
    """Mean |ln(our disturbed/nominal ISE ratio / the paper's)|."""
    from fmfc_ros.reproduction.findings import disturbance_ratios
    ratios = disturbance_ratios(rows, SCENARIOS).values()
    return sum(abs(math.log(o / p)) for o, p in ratios) / len(ratios)


def calibration_sentences(calibrations: Sequence[dict[str, Any]],
                          baseline: Sequence[dict[str, Any]] | None = None) -> list[str]:
    """The section's verdict, every number from the runs; ``baseline``: Table 5 as this
    package flies it (the unknown at its default), to say whether the margin and the
    robustness ratios move toward the paper's."""
    from fmfc_ros.reproduction.findings import disturbance_ratios, fipd_margins
    out = []
    target = TABLE_5[FIT_CELL][0]
    for c in calibrations:
        if not c['rows']:
            out.append(f'{c["candidate"]}: no value in [{c["bracket"][0]:g}, {c["bracket"][1]:g}] '
                       f'gives FiPD the paper\'s nominal ISE {target} (ISE at the ends '
                       f'{c["bracket_ise"][0]:.4f} and {c["bracket_ise"][1]:.4f}).')
            continue
        good, total = fits(c['rows'])
        rows = c['rows']
        margins = fipd_margins(rows, SCENARIOS)
        ratios = disturbance_ratios(rows, SCENARIOS)
        ours = [m[0] for m in margins.values()]
        theirs = [m[1] for m in margins.values()]
        off = sorted((r for r in rows if (r['scenario'], r['controller']) != FIT_CELL
                      and (r.get('end_reason') or abs(r['ratio'] - 1.0) > FIT_TOLERANCE)),
                     key=lambda r: -abs(math.log(r['ratio'])))
        text = (f'{c["candidate"]} at {c["value"]:.4g} (FiPD nominal ISE {c["fitted_ise"]:.4f}, '
                f'{c["runs"]} search runs'
                + (f'; 10-degree roll step rise time {c["rise_time_s"]:.3f} s, against '
                   + ', '.join(f'{r:.3f} s at {v}' for v, r in c['rise_times_s'].items())
                   if c['rise_time_s'] else '')
                + f'): {good} of {total} predicted cells within {FIT_TOLERANCE:.0%} of the paper\'s '
                f'ISE (mean |ln ratio| {log_error(rows):.2f}); FiPD\'s ISE margin over iPD '
                f'{min(ours):.1%} to {max(ours):.1%} (the paper: {min(theirs):.1%} to '
                f'{max(theirs):.1%})')
        if baseline:
            before, after = _margin_gap(baseline), _margin_gap(rows)
            text += (f', {"toward" if after < before else "away from"} the paper\'s (mean '
                     f'distance {after:.1%}, {before:.1%} as this package flies it)')
            before, after = _ratio_gap(baseline), _ratio_gap(rows)
            text += (f'; the robustness ratios move {"toward" if after < before else "away from"} '
                     f'the paper\'s (mean |ln(ours / paper)| {after:.2f}, {before:.2f} as flown '
                     'here)')
        s_, c_ = max(ratios, key=lambda k: abs(math.log(ratios[k][0] / ratios[k][1])))
        text += (f'; the robustness ratio furthest from the paper\'s: {c_} {s_} '
                 f'{ratios[(s_, c_)][0]:.2f} (paper {ratios[(s_, c_)][1]:.2f})')
        if off:
            text += ('; furthest off: ' + ', '.join(
                f'{r["controller"]} {r["scenario"]} x{r["ratio"]:.2f}'
                + (' (left the safety limits)' if r.get('end_reason') else '') for r in off[:3]))
        out.append(text + '.')
    best = best_candidate(calibrations)
    if best is not None:
        good, total = fits(best['rows'])
        verdict = ('explains' if good == total else 'does not explain')
        out.append(f'Verdict: of {len(calibrations)} candidate unknowns, {best["candidate"]} '
                   f'fits best ({good} of {total} predicted cells within {FIT_TOLERANCE:.0%}); '
                   f'a single unknown of these {verdict} Table 5'
                   + ('' if good == total else f': {total - good} cells stay unexplained') + '.')
    return out


def headline_line(calibrations: Sequence[dict[str, Any]]) -> str | None:
    """The README's one line on it."""
    best = best_candidate(calibrations)
    if best is None:
        return None
    good, total = fits(best['rows'])
    return (f'Does one unknown explain Table 5? Fitted on FiPD\'s nominal cell, the best of '
            f'{len(calibrations)} candidates ({best["candidate"]} = {best["value"]:.3g}) predicts '
            f'{good} of the other {total} cells within {FIT_TOLERANCE:.0%}: '
            + ('yes.' if good == total else 'no (docs/results.md, "Where the paper\'s numbers '
                                           'come from").'))


__all__ = ['FIT_CELL', 'FIT_TOLERANCE', 'Candidate', 'CANDIDATES', 'calibrate', 'predicted_table',
           'fits', 'log_error', 'run_calibration', 'best_candidate', 'rise_time_s', 'candidate',
           'calibration_sentences', 'headline_line']
