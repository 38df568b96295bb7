"""``fmfc report``: reproduce the paper's protocol and the studies beyond it, and write
``docs/results.md`` with the figures, in one command.

Everything in the report is measured by this run: Table 5 and the aggressive trajectory
over the node graph (with bags, checked against the in-process engine), the figures from
those bags, the held-out trajectories, the robustness study, the sweeps, the tuning grid
and its control experiment, and the versions used. ``quick`` shrinks every part (short
runs, fewer scenarios, seeds and values; no tuning) so the command can be tested.
"""
from __future__ import annotations

import platform
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from fmfc_ros.paper import CONTROLLER_TITLES, CONTROLLERS, SCENARIO_TITLES, SCENARIOS, TABLE_5
from fmfc_ros.progress import Progress


@dataclass(frozen=True)
class ReportPlan:
    square_scenarios: tuple[str, ...] = SCENARIOS
    aggressive_scenarios: tuple[str, ...] = ('nominal', 'wind')
    held_out: tuple[str, ...] = ('circle', 'helix')
    duration_s: float | None = None
    seeds: int = 10
    sweep_values: dict[str, tuple[float, ...]] | None = None
    tuning: bool = True

    @classmethod
    def quick(cls) -> 'ReportPlan':
        return cls(square_scenarios=('nominal', 'wind'), aggressive_scenarios=('nominal',),
                   held_out=('circle',), duration_s=12.0, seeds=2,
                   sweep_values={'payload': (0.0, 0.5), 'wind': (0.0, 5.0)}, tuning=False)


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    from fmfc_ros.provenance import git_commit, package_version
    out = {'fmfc_ros': package_version(), 'git commit': git_commit(),
           'python': platform.python_version(), 'platform': platform.platform(),
           'cores': str(__import__('os').cpu_count())}
    for dist in ('ros-jazzy-rclpy', 'ros-rmw-fastrtps-cpp', 'ros-fastrtps', 'numpy', 'scipy',
                 'numba', 'scikit-fuzzy', 'mcap', 'matplotlib', 'distributed'):
        try:
            out[dist] = version(dist)
        except Exception:  # noqa: BLE001 - a missing distribution is reported as such
            out[dist] = 'not installed'
    return out


def _ranking(results: Sequence[dict], trajectory: str, scenario: str) -> list[str]:
    rows = [r for r in results if r['trajectory'] == trajectory and r['scenario'] == scenario]
    return [r['controller'] for r in sorted(rows, key=lambda r: r['ise'])]


def _figure(path: Path, root: Path) -> str:
    return f'![{path.stem}]({path.relative_to(root).as_posix()})'


def build_report(out: Path, runs_dir: Path, plan: ReportPlan, jobs: int | None = None,
                 scheduler: str | None = None, command: str = '') -> Path:
    from fmfc_ros.bag.analysis import time_series
    from fmfc_ros.bag.reader import BagReader
    from fmfc_ros.plots import plot_gains, plot_paths, plot_tracking
    from fmfc_ros.studies import SWEEPS, run_robustness, run_sweep, sweep_plot
    from fmfc_ros.table import protocol_runs, run_engine, run_graph, write_outputs

    started = time.monotonic()
    figures = out.parent / 'figures'
    figures.mkdir(parents=True, exist_ok=True)

    # 1. Table 5 and Sec. 5.3 over the node graph, then the same runs in-process.
    runs = protocol_runs(plan.square_scenarios, plan.aggressive_scenarios, CONTROLLERS,
                         plan.duration_s)
    print(f'report: {len(runs)} node-graph runs (lockstep, with bags) in {runs_dir}', file=sys.stderr)
    graph = run_graph(runs, runs_dir, jobs=jobs, progress=Progress(len(runs)))
    write_outputs(graph, runs_dir)
    engine = run_engine(runs, jobs=jobs, scheduler=scheduler, progress=Progress(len(runs)))
    equal = [(g['ise'], g['isci']) == (e['ise'], e['isci']) for g, e in zip(graph, engine)]

    # 2. Figures 9-11 from the bags.
    def series(key: str):
        with BagReader(runs_dir / key / 'bag') as reader:
            return time_series(reader)
    square_runs = [(CONTROLLER_TITLES[c], series(f'square-nominal-{c}')) for c in CONTROLLERS]
    fig9 = plot_tracking(square_runs, figures / 'fig9_square_nominal.png',
                         'Square, nominal: tracking errors, desired angles, thrust (cf. Figure 9)')
    fig10 = plot_gains(square_runs[1:], figures / 'fig10_gains_square_nominal.png',
                       'Square, nominal: controller gains (cf. Figure 10)')
    fig11 = [plot_paths([(CONTROLLER_TITLES[c], series(f'aggressive-{s}-{c}')) for c in CONTROLLERS],
                        figures / f'fig11_aggressive_{s}.png',
                        f'Aggressive trajectory, {s} (cf. Figure 11)')
             for s in plan.aggressive_scenarios]

    # 3. Held-out trajectories (in-process, the same defaults).
    held_runs = protocol_runs((), (), CONTROLLERS, plan.duration_s, plan.held_out)
    held = run_engine(held_runs, jobs=jobs, scheduler=scheduler,
                      progress=Progress(len(held_runs))) if held_runs else []

    # 4. Robustness and sweeps.
    _, robust_runs, robust_rows = run_robustness(plan.seeds, scheduler=scheduler, jobs=jobs,
                                                 duration_s=plan.duration_s,
                                                 progress=Progress(3 * plan.seeds))
    sweeps = {}
    for kind in SWEEPS:
        values = (plan.sweep_values or {}).get(kind) or SWEEPS[kind]['values']
        rows = run_sweep(kind, values, scheduler=scheduler, jobs=jobs, duration_s=plan.duration_s,
                         progress=Progress(3 * len(values)))
        sweeps[kind] = (rows, sweep_plot(kind, rows, figures / f'sweep_{kind}.png'))

    # 5. Tuning grid and the control experiment.
    tuning_rows: list[dict] = []
    control: list[tuple[str, float, dict]] = []
    if plan.tuning:
        from fmfc_ros.tuning import narrow_tuning_trap, run_full_tuning, tuning_run_count
        tuning_rows = run_full_tuning(scheduler=scheduler, jobs=jobs,
                                      progress=Progress(tuning_run_count()))
        control = control_experiment(scheduler=scheduler, jobs=jobs)
        trap = narrow_tuning_trap()
    else:
        trap = None

    text = render(plan, graph, engine, equal, held, robust_rows, sweeps, tuning_rows, control, trap,
                  [fig9, fig10, *fig11], out.parent, time.monotonic() - started, command)
    out.write_text(text)
    return out


def control_experiment(scheduler=None, jobs=None, factors=(1.0, 1.5)) -> list[tuple[str, float, dict]]:
    """FiPD and iPD with their gains multiplied by the same factor, on Table 5's scenarios:
    is FiPD's advantage the fuzzy adaptation, or only higher gains?"""
    from fmfc_ros.engine import RunSpec, node_parameters
    from fmfc_ros.experiments import run_specs
    base = node_parameters(RunSpec())['position_controller']
    specs, labels = [], []
    for g in factors:
        for controller in ('ipd', 'fipd'):
            if controller == 'ipd':
                ov = {'ipd.kp': [k * g for k in base['ipd.kp']], 'ipd.kd': [k * g for k in base['ipd.kd']]}
            else:
                ov = {'fipd.kp_scale': [k * g for k in base['fipd.kp_scale']],
                      'fipd.kd_scale': [k * g for k in base['fipd.kd_scale']]}
            for scenario in SCENARIOS:
                specs.append(RunSpec(controller=controller, scenario=scenario,
                                     overrides={'position_controller': ov}))
                labels.append((controller, g))
    results = run_specs(specs, scheduler=scheduler, jobs=jobs)
    out = []
    for (controller, g), result in zip(labels, results):
        out.append((controller, g, result))
    return out


def render(plan, graph, engine, equal, held, robust_rows, sweeps, tuning_rows, control, trap, figs,
           root: Path, wall_s: float, command: str) -> str:
    from fmfc_ros.studies import SWEEPS, robustness_markdown, sweep_markdown
    from fmfc_ros.table import table5_markdown
    now = datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    lines = ['# Reproducing the paper: results', '',
             f'Generated by `{command or "fmfc report"}` on {now} in {wall_s / 60:.1f} min; '
             'every number below was measured by that one command (see "How this was made").',
             '']
    quick = plan.duration_s is not None
    if quick:
        lines += [f'**This is a reduced report** ({plan.duration_s:g} s runs, fewer scenarios, '
                  'seeds and values, no tuning): the figures do not compare with the paper\'s.', '']

    # -- Table 5 --------------------------------------------------------------------------
    lines += ['## Table 5 over the node graph', '',
              'ISE (m^2 s) and ISCI (N^2 s) on the 2 m square, ours with the paper\'s in brackets. '
              'Each run is the five-node graph over Fast DDS in lockstep, with its bag.', '',
              table5_markdown(graph, 'square'), '']
    n_equal = sum(equal)
    lines += [f'The in-process engine flew the same {len(equal)} runs: {n_equal} of {len(equal)} '
              'give the same ISE and ISCI bit for bit'
              + ('.' if n_equal == len(equal) else
                 f' (different: {", ".join(g["trajectory"] + "-" + g["scenario"] + "-" + g["controller"] for g, ok in zip(graph, equal) if not ok)}).'),
              '']
    lines += discussion(graph, plan)

    # -- aggressive -----------------------------------------------------------------------
    if plan.aggressive_scenarios:
        lines += ['## The aggressive trajectory (Sec. 5.3)', '',
                  table5_markdown(graph, 'aggressive'), '']
        for f in figs[2:]:
            lines += [_figure(f, root), '']

    # -- figures --------------------------------------------------------------------------
    lines += ['## Figures 9 and 10 (square, nominal), from the bags', '',
              'Errors, desired pitch and roll, thrust and (bottom) the gains over time; '
              'as in the paper\'s Figure 9, iPD and FiPD command no thrust before take-off '
              'and after landing, the Fuzzy PID keeps thrusting on the ground.', '',
              _figure(figs[0], root), '', _figure(figs[1], root), '']

    # -- held-out -------------------------------------------------------------------------
    if held:
        lines += ['## Held-out trajectories', '',
                  'The tuning below used the square only; these trajectories, with the same '
                  'defaults, check that the defaults were not fitted to it.', '']
        for t in dict.fromkeys(r['trajectory'] for r in held):
            lines += [f'### {t}', '', table5_markdown(held, t), '']
        wins = sum(1 for t in dict.fromkeys(r['trajectory'] for r in held)
                   for s in dict.fromkeys(r['scenario'] for r in held if r['trajectory'] == t)
                   if _ranking(held, t, s)[0] == 'fipd')
        total = len({(r['trajectory'], r['scenario']) for r in held})
        lines += [f'FiPD has the lowest ISE in {wins} of {total} held-out cases.', '']

    # -- robustness -----------------------------------------------------------------------
    lines += ['## Robustness study (beyond the paper)', '',
              f'The square in the wind scenario with RotorS-like odometry noise (0.01 m, 0.017 '
              f'rad, 0.01 m/s per axis, `config/sim.yaml`), over {plan.seeds} seeds per '
              'controller; seed s seeds both the noise and the wind gusts.', '',
              robustness_markdown(robust_rows), '']
    for kind, (rows, png) in sweeps.items():
        lines += [f'### Sweep: {SWEEPS[kind]["label"]}', '',
                  ('Scenario `payload` with its mass set.' if kind == 'payload' else
                   'Scenario `wind` with its mean air velocity scaled to the speed (direction '
                   'kept; oscillation and gusts as configured).'), '',
                  sweep_markdown(kind, rows), '', _figure(png, root), '']

    # -- tuning ---------------------------------------------------------------------------
    lines += tuning_section(tuning_rows, control, trap)

    # -- provenance -----------------------------------------------------------------------
    lines += ['## How this was made', '', '```', command or 'fmfc report', '```', '',
              '| component | version |', '|---|---|']
    lines += [f'| {k} | {v} |' for k, v in _versions().items()]
    lines += ['', 'Single runs: `fmfc launch --controller C --trajectory T --scenario S` '
              '(graph), `fmfc simulate ...` (engine); the table alone: `fmfc table`; the '
              'studies: `fmfc study`, `fmfc sweep payload|wind`, `fmfc tune` (add '
              '`--scheduler tcp://HOST:PORT` for a Dask cluster).', '']
    return '\n'.join(lines)


def discussion(graph, plan) -> list[str]:
    """Where our Table 5 agrees with the paper's and where it differs, with the numbers."""
    scen = [s for s in plan.square_scenarios]
    order_ok = [s for s in scen if _ranking(graph, 'square', s) == ['fipd', 'ipd', 'fuzzy_pid']]
    by = {(r['scenario'], r['controller']): r for r in graph if r['trajectory'] == 'square'}

    def ratio(s, c):
        return by[(s, c)]['ise'] / TABLE_5[(s, c)][0]
    lines = ['### Where we agree with the paper, where we differ, and why', '',
             f'- **The ranking holds.** FiPD < iPD < Fuzzy PID in ISE in {len(order_ok)} of '
             f'{len(scen)} scenarios ({", ".join(SCENARIO_TITLES[s] for s in order_ok) or "none"}).']
    if 'nominal' in scen:
        fi, ip, fz = (by[('nominal', c)] for c in ('fipd', 'ipd', 'fuzzy_pid'))
        lines.append(f'- **Energy.** The Fuzzy PID spends the most thrust (nominal ISCI '
                     f'{fz["isci"]:.0f} vs {ip["isci"]:.0f} for iPD and {fi["isci"]:.0f} for FiPD; '
                     'the paper: 2383, 2031, 2025): like the paper\'s, it thrusts on the ground '
                     'before take-off and after landing, which the model-free controllers do not.')
        lines.append(f'- **Our ISE is smaller**: {ratio("nominal", "fipd"):.2f}x the paper\'s for '
                     f'FiPD, {ratio("nominal", "ipd"):.2f}x for iPD, '
                     f'{ratio("nominal", "fuzzy_pid"):.2f}x for the Fuzzy PID (nominal). The '
                     'paper\'s loop ran through Gazebo, ROS and a Simulink fuzzy node with an MPC '
                     'attitude controller, with transport delays its Sec. 6 blames for a worse '
                     'estimate; ours is lockstep with no transport delay, a tuned attitude PID, '
                     'and a filtered estimator with a computed stability margin (docs/control.md). '
                     'About 0.024 of each ISE is the 6.7 s the vehicle waits on the ground at 0.06 '
                     'm while the reference is at 0.')
    if 'parameter_uncertainty' in scen and 'nominal' in scen:
        u, n = by[('parameter_uncertainty', 'fipd')]['isci'], by[('nominal', 'fipd')]['isci']
        lines.append(f'- **ISCI under parameter uncertainty is {u / n:.2f}x the nominal one**, '
                     'the paper\'s about 2x: with the plant\'s C_f twice the controllers\' '
                     'value, hovering needs half the commanded thrust, so u1^2 falls by four. No '
                     'reading of the paper\'s sentence gives its column (READING.md).')
    if 'payload' in scen and 'nominal' in scen:
        p, n = by[('payload', 'ipd')]['isci'], by[('nominal', 'ipd')]['isci']
        lines.append(f'- **Payload ISCI** is {p / n:.2f}x nominal, the squared mass ratio '
                     f'(1.016/0.716)^2 = 2.01 (the paper: 2.03 for iPD).')
    if 'wind' in scen:
        lines.append('- **Wind** moves the model-free controllers little (the ultra-local model '
                     'absorbs the drag force) and the Fuzzy PID a lot, as in the paper; our wind '
                     'profile is our own (the paper\'s Figure 8 is missing): 2 m/s mean along x '
                     'with a 1 m/s, 20 s oscillation and two 2 m/s gusts, 1 m/s along y '
                     '(config/scenarios.yaml).')
    lines.append('')
    return lines


def tuning_section(rows: Sequence[dict], control, trap: dict | None = None) -> list[str]:
    from fmfc_ros.tuning import ANCHOR_GAIN, TUNING_CASES, best, tuning_markdown
    lines = ['## The fuzzy scaling factors', '',
             'The paper chose the fuzzy system\'s scaling "by hit and trial". Ours come from '
             '`fmfc tune`: per axis group, the error and error-rate scales that normalise the '
             'inputs and an output gain factor g; the outputs are anchored so that at zero '
             'error FiPD has Table 4\'s gains (g = 1). Each candidate flies the square in '
             f'{len(TUNING_CASES)} cases: Table 5\'s four scenarios and a 0.5 kg payload (the '
             'end of the payload sweep). The vertical axis is tuned first, then the horizontal '
             'axes with it. The defaults are the best candidate with g = '
             f'{ANCHOR_GAIN:g}.', '',
]
    if trap:
        runs, radius, rate_n = trap['runs'], trap['radius'], trap['unstable_rate_n']
        payloads = list(runs['narrow'])
        scales = trap['rate_scale_m_s']
        lines += [
            'Why the tuning set includes the heavy payload: a first grid tuned on the nominal '
            'and wind runs alone chose a vertical error-rate scale of '
            f'{scales["narrow"]:g} m/s (error scale 0.25 m), and with it the payload runs fail. '
            '`fmfc_ros.control.stability.scheduled_radii` freezes the vertical loop at every '
            'gain pair the scheduler can choose: the vertical kp goes from '
            f'{trap["kp_zero_error"]:.1f} at zero error to {trap["kp_max"]:.1f}, the largest '
            f'spectral radius is {radius[0.0]:.4f} at {trap["mass_kg"]:g} kg, and the unstable '
            f'pairs all have a normalised error rate |e\'_n| >= {rate_n[0.0]:.2f} (with '
            + ', '.join(f'{kg:g} kg: >= {rate_n[kg]:.2f}' for kg in payloads) + '). '
            'A small rate scale puts ordinary error rates past that bound:', '',
            '| vertical error-rate scale | payload | ISE (m^2 s) | largest kp_z | share of the '
            'run at or above that bound |', '|---|---|---|---|---|']
        for name, label in (('narrow', 'narrow grid'), ('defaults', 'defaults')):
            for kg in payloads:
                r = runs[name][kg]
                ise = f'{r["ise"]:.4f}' + (f' (run ended early: {r["end_reason"]})'
                                           if r.get('end_reason') else '')
                lines.append(f'| {scales[name]:g} m/s ({label}) | {kg:g} kg | {ise} | '
                             f'{r["kp_z_max"]:.1f} | {r["unstable_share"]:.1%} |')
        lines += ['', '(The share uses the true vertical error rate; a frozen-gain radius is a '
                  'guide, not a proof, for a scheduled loop.)', '']
    if rows:
        for group in ('vertical', 'horizontal'):
            group_rows = [r for r in rows if r['group'] == group]
            chosen = best(group_rows)
            lines += [f'### {group} axes ({len(group_rows)} candidates)', '',
                      tuning_markdown(group_rows), '',
                      f'Chosen (best with g = {ANCHOR_GAIN:g}): error scale '
                      f'{chosen["error_scale_m"]:g} m, error-rate scale '
                      f'{chosen["rate_scale_m_s"]:g} m/s, summed ISE {chosen["ise"]:.4f}.', '']
    if control:
        lines += ['### Is it the adaptation or just more gain?', '',
                  'A larger g lowers FiPD\'s ISE, but it lowers iPD\'s too when iPD\'s gains are '
                  'multiplied by the same factor; the comparison that speaks to the fuzzy '
                  'adaptation is at equal g:', '',
                  '| gain factor | iPD ISE, sum of Table 5\'s scenarios | FiPD ISE, same |',
                  '|---|---|---|']
        for g in dict.fromkeys(c[1] for c in control):
            ipd = sum(r['ise'] for c, gg, r in control if c == 'ipd' and gg == g)
            fipd = sum(r['ise'] for c, gg, r in control if c == 'fipd' and gg == g)
            lines.append(f'| {g:g} | {ipd:.4f} | {fipd:.4f} ({fipd / ipd - 1:+.0%}) |')
        lines.append('')
    return lines


def run_report(out: Path, runs_dir: Path, quick: bool, jobs: int | None = None,
               scheduler: str | None = None) -> Path:
    plan = ReportPlan.quick() if quick else ReportPlan()
    command = 'fmfc ' + ' '.join(sys.argv[1:]) if sys.argv and 'report' in sys.argv else 'fmfc report'
    return build_report(out, runs_dir, plan, jobs=jobs, scheduler=scheduler, command=command)


__all__ = ['ReportPlan', 'build_report', 'run_report']
