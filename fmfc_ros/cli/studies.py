"""``fmfc study``, ``sweep``, ``tune``, ``report`` and ``table``: the paper's protocol
and the studies around it, many runs on a pool of workers."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from fmfc_ros.cli import options
from fmfc_ros.cli.common import CliError, add_vehicle_options

#: ``fmfc tune``'s controllers when ``--controllers`` is not given.
TUNED_BY_DEFAULT = ('fipd',)


def check_specs(specs, option: str) -> None:
    """Build every node's core for each run (what the engine does first), so that a run
    the options make impossible is refused before the first one flies."""
    from fmfc_ros.engine.flight import Engine
    from fmfc_ros.params.files import ParameterError
    for spec in specs:
        try:
            Engine(spec, warm=False)
        except ParameterError as exc:
            raise CliError(f'{option}: {exc}') from None


def check_results(out: Path | None, names, force: bool) -> None:
    """``--out``: a directory, without the result files unless ``--force``."""
    options.output_directory('--out', out)
    for name in names if out is not None else ():
        if (out / name).exists() and not force:
            raise CliError(f'{out / name} exists; pass --force to overwrite it')


def _cmd_table(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.paper import CONTROLLERS, SCENARIOS
    from fmfc_ros.reproduction.progress import Progress
    from fmfc_ros.reproduction.table import (SUMMARY_KEYS, protocol_runs, run_engine, run_graph,
                                table5_markdown, write_outputs)

    for name in args.scenarios or ():
        if name not in SCENARIOS:
            raise CliError(f'--scenarios: unknown scenario {name!r}; valid: {", ".join(SCENARIOS)}')
    check_controllers(args.controllers)
    if args.scheduler and not args.engine:
        raise CliError('--scheduler runs in-process engine runs on a Dask cluster: add --engine')
    runs = protocol_runs(square_scenarios=args.scenarios or SCENARIOS,
                         aggressive_scenarios=() if args.no_aggressive else ('nominal', 'wind'),
                         controllers=args.controllers or CONTROLLERS, duration_s=args.duration,
                         extra_trajectories=tuple(args.held_out or ()), vehicle=args.vehicle)
    check_specs([run.spec() for run in runs], '--held-out' if args.held_out else 'the runs')
    out = Path(args.out) if args.out else Path('runs') / ('table-engine' if args.engine else 'table')
    options.output_directory('--out', out)   # finished runs found there are reused
    options.stop_before_running()
    progress = Progress(len(runs), label='runs')
    if args.engine:
        results = run_engine(runs, jobs=args.jobs, scheduler=args.scheduler, progress=progress)
    else:
        results = run_graph(runs, out, jobs=args.jobs, progress=progress)
    files = write_outputs(results, out)
    if args.json:
        print(json.dumps([{k: r.get(k) for k in SUMMARY_KEYS} for r in results]))
        return 0
    where = 'in-process engine' if args.engine else 'node graph, lockstep'
    for trajectory in dict.fromkeys(r['trajectory'] for r in results):
        print(f'\n{trajectory}: ISE (m^2 s) / ISCI (N^2 s), {where}'
              + (", the paper's Table 5 in brackets" if trajectory == 'square' else ''))
        print(table5_markdown(results, trajectory))
    print('\nwritten: ' + ', '.join(str(f) for f in files))
    return 0


def check_controllers(names) -> None:
    """``--controllers``: built-ins or plugins (fmfc_ros.control.registry)."""
    from fmfc_ros.control.registry import position_controller_names
    valid = position_controller_names()
    for name in names or ():
        if name not in valid:
            raise CliError(f'--controllers: unknown controller {name!r}; valid: {", ".join(valid)}')


def _study_progress(total: int, label: str):
    from fmfc_ros.reproduction.progress import Progress
    return Progress(total, label=label)


def _write_outputs(out: Path | None, name: str, markdown: str, data) -> list[Path]:
    if out is None:
        return []
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / f'{name}.md', out / f'{name}.json'
    md.write_text(markdown + '\n')
    js.write_text(json.dumps(data, indent=1, default=str) + '\n')
    return [md, js]


def _cmd_study(args: argparse.Namespace) -> int:
    if args.kind == 'airframes':
        return _cmd_airframes(args)
    if args.kind == 'calibrate':
        return _cmd_calibrate(args)
    if args.airframes:
        raise CliError('--airframes chooses the airframes of `fmfc study airframes`; for the '
                       'robustness study give one with --vehicle')
    from fmfc_ros.reproduction.studies import robustness_markdown, run_robustness
    from fmfc_ros.reproduction.paper import CONTROLLERS
    args.seeds = 10 if args.seeds is None else args.seeds
    check_controllers(args.controllers)
    controllers = tuple(args.controllers or CONTROLLERS)
    out = Path(args.out) if args.out else None
    check_results(out, ('robustness.md', 'robustness.json'), args.force)
    options.stop_before_running()
    progress = _study_progress(len(controllers) * args.seeds, 'runs')
    specs, results, rows = run_robustness(args.seeds, scheduler=args.scheduler, jobs=args.jobs,
                                          duration_s=args.duration, controllers=controllers,
                                          progress=progress, vehicle=args.vehicle)
    text = robustness_markdown(rows)
    files = _write_outputs(out, 'robustness', text, {'rows': rows, 'runs': results})
    print(json.dumps(rows) if args.json else text)
    if files:
        print('written: ' + ', '.join(map(str, files)), file=sys.stderr)
    return 0


def _cmd_airframes(args: argparse.Namespace) -> int:
    """``fmfc study airframes``: the model-free controllers on every airframe."""
    from fmfc_ros.model.vehicle import vehicle_file
    from fmfc_ros.params.files import ParameterError
    from fmfc_ros.reproduction.airframes import (TRAJECTORIES, airframe_findings, airframe_specs,
                                                 airframes_markdown, run_airframes, vehicles)
    from fmfc_ros.reproduction.paper import SCENARIOS
    for given, option in ((args.seeds, '--seeds'), (args.controllers, '--controllers'),
                          (args.vehicle, '--vehicle')):
        if given is not None:
            raise CliError(f'{option} is not an option of `fmfc study airframes` (it flies '
                           'every controller of the study on the airframes of --airframes)')
    chosen = tuple(args.airframes or vehicles())
    for name in chosen:
        try:
            vehicle_file(name, '--airframes')
        except ParameterError as exc:
            raise CliError(str(exc)) from None
    out = Path(args.out) if args.out else None
    check_results(out, ('airframes.md', 'airframes.json'), args.force)
    options.stop_before_running()
    total = len(airframe_specs(chosen, TRAJECTORIES, SCENARIOS))
    rows = run_airframes(chosen, duration_s=args.duration, jobs=args.jobs,
                         scheduler=args.scheduler, progress=_study_progress(total, 'runs'))
    parts = [f'{trajectory}:\n\n{airframes_markdown(rows, trajectory)}' for trajectory in TRAJECTORIES]
    text = '\n\n'.join(parts + ['\n'.join(f'- {s}' for s in airframe_findings(rows))])
    files = _write_outputs(out, 'airframes', text, rows)
    print(json.dumps(rows) if args.json else text)
    if files:
        print('written: ' + ', '.join(map(str, files)), file=sys.stderr)
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    """``fmfc study calibrate``: one unknown fitted on one cell of Table 5."""
    from fmfc_ros.reproduction.calibration import calibration_sentences, run_calibration
    from fmfc_ros.reproduction.table import table5_markdown
    for given, option in ((args.seeds, '--seeds'), (args.controllers, '--controllers'),
                          (args.vehicle, '--vehicle'), (args.airframes, '--airframes')):
        if given is not None:
            raise CliError(f'{option} is not an option of `fmfc study calibrate` (it fits on '
                           "FiPD's nominal cell of Table 5, the Hummingbird's)")
    out = Path(args.out) if args.out else None
    check_results(out, ('calibration.md', 'calibration.json'), args.force)
    options.stop_before_running()
    calibrations = run_calibration(args.duration, jobs=args.jobs, scheduler=args.scheduler)
    parts = [f'{c["candidate"]} ({c["description"]}):\n\n{table5_markdown(c["rows"], "square")}'
             for c in calibrations if c['rows']]
    text = '\n\n'.join(parts + ['\n'.join(f'- {s}' for s in calibration_sentences(calibrations))])
    files = _write_outputs(out, 'calibration', text, calibrations)
    print(json.dumps(calibrations, default=str) if args.json else text)
    if files:
        print('written: ' + ', '.join(map(str, files)), file=sys.stderr)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.studies import (SWEEPS, run_sweep, sweep_markdown, sweep_plot,
                                               sweep_specs)
    from fmfc_ros.reproduction.paper import CONTROLLERS
    values = tuple(args.values) if args.values else SWEEPS[args.kind]['values']
    check_controllers(args.controllers)
    controllers = tuple(args.controllers or CONTROLLERS)
    for value in values:   # each value as the scenario's Spec takes it (kg or m/s)
        check_specs(sweep_specs(args.kind, (value,), controllers[:1], duration_s=args.duration),
                    f'--values {value:g}')
    out = Path(args.out) if args.out else None
    check_results(out, [f'sweep_{args.kind}.{ext}' for ext in ('md', 'json', 'png')], args.force)
    options.stop_before_running()
    progress = _study_progress(len(controllers) * len(values), 'runs')
    rows = run_sweep(args.kind, values, scheduler=args.scheduler, jobs=args.jobs,
                     duration_s=args.duration, controllers=controllers, progress=progress,
                     vehicle=args.vehicle)
    text = sweep_markdown(args.kind, rows)
    files = _write_outputs(out, f'sweep_{args.kind}', text, rows)
    if out is not None:
        files.append(sweep_plot(args.kind, rows, out / f'sweep_{args.kind}.png'))
    print(json.dumps(rows) if args.json else text)
    if files:
        print('written: ' + ', '.join(map(str, files)), file=sys.stderr)
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.tuning import (GROUPS, TUNED_CONTROLLERS, run_full_tuning, tuned_overrides,
                                 tuning_markdown, tuning_run_count)
    controllers = tuple(args.controllers or TUNED_BY_DEFAULT)
    for name in controllers:
        if name not in TUNED_CONTROLLERS:
            raise CliError(f'--controllers: {name!r} has no tuning grid; grids: '
                           f'{", ".join(TUNED_CONTROLLERS)}')
    out = Path(args.out) if args.out else None
    check_results(out, ('tuning.md', 'tuning.json'), args.force)
    options.stop_before_running()
    progress = _study_progress(tuning_run_count(controllers), 'runs')
    rows, parts = [], []
    for controller in controllers:
        mine = run_full_tuning(scheduler=args.scheduler, jobs=args.jobs, duration_s=args.duration,
                               progress=progress, controller=controller, vehicle=args.vehicle)
        rows += mine
        for group in GROUPS:
            group_rows = [r for r in mine if r['group'] == group]
            parts.append(f'{controller}, {group} axes, best of {len(group_rows)}:\n\n'
                         + tuning_markdown(group_rows))
        parts.append(f'{controller}: tuned overrides (position_controller): '
                     + json.dumps(tuned_overrides(mine, anchored=controller == 'fipd')))
    text = '\n\n'.join(parts)
    _write_outputs(out, 'tuning', text, rows)
    print(json.dumps(rows) if args.json else text)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.report import run_report
    out = Path(args.out)   # rewritten on purpose: the report is generated
    if out.is_dir():
        raise CliError(f'--out {out} is a directory; give the Markdown file to write')
    if not out.parent.is_dir():
        raise CliError(f'directory {out.parent} does not exist')
    readme = Path(args.readme) if args.readme else None
    if readme is not None and not readme.is_file():
        raise CliError(f"--readme {readme}: no such file (its headline block is rewritten; "
                       "'' for none)")
    options.output_directory('--runs', Path(args.runs))
    options.stop_before_running()
    path = run_report(out, Path(args.runs), quick=args.quick, jobs=args.jobs,
                      scheduler=args.scheduler, readme=readme)
    print(f'written: {path} and its figures in {path.parent / "figures"}')
    return 0


def _pool_options(p: argparse.ArgumentParser,
                  controllers: str = "position controllers (default: the paper's three; "
                                     "plugins too)",
                  results: str = '.md/.json') -> None:
    """The options of the studies that fly runs on a pool of workers."""
    p.add_argument('--controllers', nargs='+', help=controllers)
    p.add_argument('--jobs', type=options.JOBS, default=os.cpu_count() or 1,
                   help='local worker processes (default: the core count)')
    p.add_argument('--scheduler', type=options.scheduler_address, default=None,
                   metavar='tcp://HOST:PORT', help='run on this Dask distributed scheduler instead')
    p.add_argument('--duration', type=options.DURATION, default=None,
                   help="seconds per run (default: the trajectory's duration)")
    p.add_argument('--out', default=None, help=f'directory for the {results} results')
    p.add_argument('--force', action='store_true', help='overwrite result files in --out')
    p.add_argument('--json', action='store_true', help='print JSON')
    add_vehicle_options(p, nominal=False)


def _add_study_parsers(sub) -> None:
    study = sub.add_parser('study', help='robustness (noise and wind seeds, mean and spread) '
                           'or airframes (the controllers on every airframe)')
    study.add_argument('kind', nargs='?', default='robustness',
                       choices=('robustness', 'airframes', 'calibrate'),
                       help='robustness (default), airframes (docs/vehicles.md) or calibrate '
                            "(one unknown fitted on one cell of Table 5)")
    study.add_argument('--seeds', type=options.SEEDS, default=None,
                       help='robustness: seeds per controller (default 10)')
    study.add_argument('--airframes', nargs='+', metavar='NAME',
                       help='airframes: the airframes to fly (default: every packaged one)')
    _pool_options(study)
    study.set_defaults(func=_cmd_study)

    sweep = sub.add_parser('sweep', help='ISE against payload mass or wind mean speed')
    sweep.add_argument('kind', choices=('payload', 'wind'))
    sweep.add_argument('--values', type=options.finite_float, nargs='+',
                       help="swept values (kg or m/s; default: the sweep's own six)")
    _pool_options(sweep, results='.md/.json/.png')
    sweep.set_defaults(func=_cmd_sweep)

    tune = sub.add_parser('tune', help='the sweep behind the fuzzy scaling factors')
    _pool_options(tune, controllers='position controllers with a tuning grid (default: '
                                     + ', '.join(TUNED_BY_DEFAULT) + ')')
    tune.set_defaults(func=_cmd_tune)


def _add_report_parser(sub) -> None:
    report = sub.add_parser('report', help='reproduce everything and write docs/results.md')
    report.add_argument('--out', default='docs/results.md', help='the Markdown report to write')
    report.add_argument('--runs', default='runs/report',
                        help='directory for the node-graph runs and bags (reused if complete)')
    report.add_argument('--readme', default='README.md',
                        help="the README whose headline block is rewritten ('' for none)")
    report.add_argument('--quick', action='store_true',
                        help='a reduced report (short runs, fewer cases, no tuning)')
    report.add_argument('--jobs', type=options.JOBS, default=os.cpu_count() or 1,
                        help='local worker processes (default: the core count)')
    report.add_argument('--scheduler', type=options.scheduler_address, default=None,
                        metavar='tcp://HOST:PORT',
                        help='run the in-process studies on this Dask scheduler')
    report.set_defaults(func=_cmd_report)


def _add_table_parser(sub) -> None:
    table = sub.add_parser('table', help="the paper's protocol (Table 5) beside its values")
    table.add_argument('--engine', action='store_true',
                       help='fly the runs in-process instead of over the node graph')
    table.add_argument('--jobs', type=options.JOBS, default=os.cpu_count() or 1,
                       help='runs in parallel (default: the core count)')
    table.add_argument('--out', default=None,
                       help='directory for the runs, their bags and table.md/csv '
                       '(default runs/table); finished runs found there are reused')
    table.add_argument('--scenarios', nargs='+', help='square scenarios (default: all four)')
    table.add_argument('--controllers', nargs='+', help='controllers (default: all three)')
    table.add_argument('--duration', type=options.DURATION, default=None,
                       help='seconds per run (default: each trajectory\'s duration)')
    table.add_argument('--no-aggressive', action='store_true',
                       help='skip the aggressive trajectory')
    table.add_argument('--held-out', nargs='+', metavar='TRAJECTORY',
                       help='also fly these trajectories (nominal and wind), e.g. circle helix')
    table.add_argument('--scheduler', type=options.scheduler_address, default=None,
                       metavar='tcp://HOST:PORT',
                       help='with --engine: run on this Dask scheduler')
    table.add_argument('--json', action='store_true', help='print the per-run objects as JSON')
    add_vehicle_options(table, nominal=False)
    table.set_defaults(func=_cmd_table)


def add_parsers(sub) -> None:
    """``study``, ``sweep``, ``tune``, ``report`` and ``table``, in the order ``fmfc --help``
    lists them."""
    _add_study_parsers(sub)
    _add_report_parser(sub)
    _add_table_parser(sub)
