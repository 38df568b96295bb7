"""The model-free claim on airframes the gains were not chosen for (``fmfc study airframes``).

Every packaged airframe (config/vehicles/) flies the square and the held-out trajectories
in Table 5's four scenarios with:

- FiPD, iPD and the Fuzzy PID exactly as tuned for the Hummingbird, ``lambda_z`` included
  (``model_free.lambda_mass_kg`` 0: Table 4's value on every airframe);
- FiPD and iPD with their one physical constant rescaled: ``lambda_z`` stands for 1/m and
  is scaled by the Hummingbird's mass over the airframe's (the package's default);
- RotorS's Lee controller with the airframe's own RotorS gains, as the reference, when it
  is registered.

The inner loop is each airframe's own (its vehicle file's attitude gains), as RotorS gives
each airframe its own controller parameters. Every run is an engine run; the sentences
are computed from them (``airframe_findings``).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Sequence

from fmfc_ros.engine.batch import run_specs
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.reproduction.paper import CONTROLLER_TITLES, SCENARIO_TITLES, SCENARIOS

#: The trajectories of the study: the protocol's square and the held-out ones.
TRAJECTORIES = ('square', 'circle', 'helix')
#: An as-tuned run "absorbs the mismatch" when it stays within the safety limits and its
#: ISE is at most this times the rescaled run's of the same case (this study's criterion).
ABSORBED_ISE_FACTOR = 2.0


@dataclass(frozen=True)
class Variant:
    """A controller as the study flies it: ``key`` names it in the tables."""
    key: str
    controller: str
    title: str
    overrides: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()

    def node_overrides(self) -> dict[str, dict[str, Any]]:
        return {node: dict(values) for node, values in self.overrides}


_AS_TUNED = (('position_controller', (('model_free.lambda_mass_kg', 0.0),)),)


def variants() -> tuple[Variant, ...]:
    """The controllers of the study (Lee only where it is registered)."""
    from fmfc_ros.control.registry import position_controller_names
    out = [Variant(f'{c}_as_tuned', c, f'{CONTROLLER_TITLES[c]}, as tuned', _AS_TUNED)
           for c in ('fipd', 'ipd')]
    out.append(Variant('fuzzy_pid_as_tuned', 'fuzzy_pid',
                       f'{CONTROLLER_TITLES["fuzzy_pid"]}, as tuned'))
    out += [Variant(f'{c}_rescaled', c, f'{CONTROLLER_TITLES[c]}, lambda_z rescaled')
            for c in ('fipd', 'ipd')]
    if 'lee' in position_controller_names():
        out.append(Variant('lee', 'lee', "Lee (RotorS), the airframe's RotorS gains"))
    return tuple(out)


def vehicles() -> tuple[str, ...]:
    """The packaged airframes, the default (config/vehicle.yaml's) first."""
    from fmfc_ros.model.vehicle import vehicle_names
    default = node_parameters(RunSpec())['sim_node']['vehicle_name']
    return (default,) + tuple(v for v in vehicle_names() if v != default)


def rescale_is_identity(vehicle: str) -> bool:
    """lambda_z's rescale changes nothing on the airframe it was chosen for."""
    params = node_parameters(RunSpec(vehicle=vehicle))['position_controller']
    return params['model_free.lambda_mass_kg'] == params['vehicle.mass_kg']


def airframe_specs(vehicle_list: Sequence[str] | None = None,
                   trajectories: Sequence[str] = TRAJECTORIES,
                   scenarios: Sequence[str] = SCENARIOS, duration_s: float | None = None
                   ) -> list[tuple[dict[str, Any], RunSpec]]:
    """(what the row is, the run) for every case of the study."""
    out = []
    for vehicle in vehicle_list or vehicles():
        identity = rescale_is_identity(vehicle)
        for variant in variants():
            if variant.key.endswith('_rescaled') and identity:
                continue
            for trajectory in trajectories:
                for scenario in scenarios:
                    case = {'vehicle': vehicle, 'variant': variant.key,
                            'controller': variant.controller, 'trajectory': trajectory,
                            'scenario': scenario, 'overrides': variant.node_overrides(),
                            'duration_s': duration_s}
                    out.append((case, RunSpec(controller=variant.controller,
                                              trajectory=trajectory, scenario=scenario,
                                              duration_s=duration_s, vehicle=vehicle,
                                              overrides=variant.node_overrides())))
    return out


def run_airframes(vehicle_list: Sequence[str] | None = None,
                  trajectories: Sequence[str] = TRAJECTORIES,
                  scenarios: Sequence[str] = SCENARIOS, duration_s: float | None = None,
                  jobs: int | None = None, scheduler: str | None = None,
                  progress=None) -> list[dict[str, Any]]:
    """One row per case: the case, ISE, ISCI and why it ended early (or None)."""
    cases = airframe_specs(vehicle_list, trajectories, scenarios, duration_s)

    def done(i, summary):
        if progress:
            c = cases[i][0]
            progress.finished(f'{c["vehicle"]} {c["variant"]} {c["trajectory"]} {c["scenario"]}',
                              f'ISE {summary["ise"]:.4f}')
    results = run_specs([spec for _, spec in cases], scheduler=scheduler, jobs=jobs,
                        on_done=done)
    return [{**case, 'ise': r['ise'], 'isci': r['isci'], 'sim_s': r['sim_s'],
             'end_reason': r.get('end_reason')} for (case, _), r in zip(cases, results)]


def airframe_summary(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The section's opening sentences: what was flown, from the parameters it was flown with."""
    names = list(dict.fromkeys(r['vehicle'] for r in rows))
    described = []
    for name in names:
        p = node_parameters(RunSpec(vehicle=name))['position_controller']
        lam, mass = p['model_free.lambda'][2], p['vehicle.mass_kg']
        ratio = p['model_free.lambda_mass_kg'] / mass
        described.append(f'{name} ({len(p["vehicle.rotors.angle_rad"])} rotors, {mass:g} kg, '
                         f'lambda_z {lam:g} as tuned, {lam * ratio:.3g} rescaled)')
    trajectories = list(dict.fromkeys(r['trajectory'] for r in rows))
    scenarios = [SCENARIO_TITLES[s] for s in dict.fromkeys(r['scenario'] for r in rows)]
    return [f'{len(rows)} engine runs: every airframe of config/vehicles/ ({"; ".join(described)})',
            f'on {", ".join(trajectories)} in the scenarios {", ".join(scenarios)}.',
            f'FiPD, iPD and the Fuzzy PID fly with the gains chosen for the {names[0]}; "as '
            'tuned" keeps lambda_z too (model_free.lambda_mass_kg 0), "lambda_z rescaled" '
            f'scales it by the {names[0]}\'s mass over the airframe\'s (the default; on the '
            f'{names[0]} it is the same run, not repeated).'
            + (' Lee flies with each airframe\'s RotorS gains.' if any(
                r['variant'] == 'lee' for r in rows) else ''),
            'The inner loop is each airframe\'s own attitude PID (its vehicle file; docs/vehicles.md).',
            'A cell is ISE (m^2 s) / ISCI (N^2 s), or the safety limit a run left and when.']


# -- what the rows say ---------------------------------------------------------------------
_LIMIT = re.compile(r'\((safety\.\w+)\) at t = ([0-9.]+) s')


def ended(row: dict[str, Any]) -> str | None:
    """``safety.<limit> at <t> s`` for a run that left the safety limits, else None."""
    reason = row.get('end_reason')
    if not reason:
        return None
    match = _LIMIT.search(reason)
    return f'{match.group(1)} at {float(match.group(2)):.1f} s' if match else reason


def cell(row: dict[str, Any]) -> str:
    """A table cell: ``ISE / ISCI``, or where the run left the limits."""
    stop = ended(row)
    return f'left the limits: {stop}' if stop else f'{row["ise"]:.4f} / {row["isci"]:.0f}'


def airframes_markdown(rows: Sequence[dict[str, Any]], trajectory: str) -> str:
    """One table: a row per airframe and controller, a column per scenario."""
    titles = {v.key: v.title for v in variants()}
    scenarios = list(dict.fromkeys(r['scenario'] for r in rows))
    by = {(r['vehicle'], r['variant'], r['scenario']): r for r in rows
          if r['trajectory'] == trajectory}
    lines = ['| airframe | controller | ' + ' | '.join(f'{SCENARIO_TITLES[s]}: ISE / ISCI'
                                                     for s in scenarios) + ' |',
             '|---|---|' + '---|' * len(scenarios)]
    for vehicle in dict.fromkeys(r['vehicle'] for r in rows):
        for variant in dict.fromkeys(r['variant'] for r in rows):
            if (vehicle, variant, scenarios[0]) not in by:
                continue
            lines.append(f'| {vehicle} | {titles.get(variant, variant)} | ' + ' | '.join(
                cell(by[(vehicle, variant, s)]) for s in scenarios) + ' |')
    return '\n'.join(lines)


def airframe_findings(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The section's sentences, each computed from ``rows``."""
    out = []
    all_vehicles = list(dict.fromkeys(r['vehicle'] for r in rows))
    home, others = all_vehicles[0], all_vehicles[1:]
    titles = {v.key: v.title for v in variants()}
    case = lambda r: (r['trajectory'], r['scenario'])    # noqa: E731
    for controller in ('fipd', 'ipd', 'fuzzy_pid'):
        name = CONTROLLER_TITLES[controller]
        for vehicle in others:
            mine = [r for r in rows if r['vehicle'] == vehicle and r['controller'] == controller]
            tuned = [r for r in mine if r['variant'].endswith('_as_tuned')]
            scaled = {case(r): r for r in mine if r['variant'].endswith('_rescaled')}
            left = [r for r in tuned if ended(r)]
            text = (f'{name} as tuned for the {home} on the {vehicle}: {len(tuned) - len(left)} '
                    f'of {len(tuned)} runs stayed within the safety limits')
            if left:
                first = min(left, key=case)
                text += (f' (e.g. {first["trajectory"]}, {SCENARIO_TITLES[first["scenario"]]}: '
                         f'{ended(first)})')
            if not scaled:
                out.append(text + ('; its gains carry over (it has no lambda to rescale).'
                                   if not left else '; it has no lambda to rescale.'))
                continue
            scaled_left = [r for r in scaled.values() if ended(r)]
            kept = [r for r in tuned if not ended(r) and not ended(scaled[case(r)])]
            worst = max(kept, key=lambda r: r['ise'] / scaled[case(r)]['ise'], default=None)
            if worst is not None:
                ratio = worst['ise'] / scaled[case(worst)]['ise']
                text += (f'; the worst of those has {ratio:.2f} times the ISE of the same case '
                         f'with lambda_z rescaled ({worst["trajectory"]}, '
                         f'{SCENARIO_TITLES[worst["scenario"]]})')
            text += (f'; rescaled, {len(scaled) - len(scaled_left)} of {len(scaled)} stayed '
                     'within the limits')
            if not left and (worst is None or ratio <= ABSORBED_ISE_FACTOR):
                verdict = (f'the estimator absorbs the mismatch (no run left the limits, none '
                           f'above {ABSORBED_ISE_FACTOR:g} times the rescaled ISE)')
            elif not scaled_left and left:
                verdict = 'the one-number rescale is needed to stay within the limits, and enough'
            elif not scaled_left:
                verdict = (f'the one-number rescale is needed for the tracking (ISE above '
                           f'{ABSORBED_ISE_FACTOR:g} times), and enough')
            else:
                verdict = 'even the rescale is not enough'
            out.append(f'{text}: {verdict}.')
    lee = [r for r in rows if r['variant'] == 'lee']
    if lee:
        for vehicle in all_vehicles:
            ref = next((r for r in lee if r['vehicle'] == vehicle and r['trajectory'] == 'square'
                        and r['scenario'] == 'nominal'), None)
            best = [r for r in rows if r['vehicle'] == vehicle and r['trajectory'] == 'square'
                    and r['scenario'] == 'nominal' and r['variant'] != 'lee' and not ended(r)]
            if ref is None or ended(ref) or not best:
                continue
            top = min(best, key=lambda r: r['ise'])
            out.append(f'On the {vehicle} (square, nominal) the best model-free run is '
                       f'{titles[top["variant"]]}: ISE {top["ise"]:.4f} m^2 s, '
                       f'{top["ise"] / ref["ise"]:.2f} times Lee\'s {ref["ise"]:.4f} with its '
                       'RotorS gains.')
    return out


__all__ = ['TRAJECTORIES', 'ABSORBED_ISE_FACTOR', 'Variant', 'airframe_summary', 'rescale_is_identity', 'variants', 'vehicles', 'airframe_specs', 'run_airframes',
           'ended', 'cell', 'airframes_markdown', 'airframe_findings']
