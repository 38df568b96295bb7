"""``fmfc``: the project's entry script (there is no ros2 CLI or launch in the pip world).

Sub-commands are registered here and implemented next to what they drive. Errors in
parameters, files or options print one line naming the problem and exit non-zero.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import yaml

EXIT_USAGE = 2


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``NODE.PARAM=VALUE`` strings into {node: {param: value}} (VALUE read as YAML)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, text = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not param:
            raise CliError(f'--set {item!r}: expected NODE.PARAM=VALUE, e.g. '
                           'sim_node.odometry_noise.enabled=true')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise CliError(f'--set {item!r}: the value is not valid YAML ({exc})') from exc
        out.setdefault(node, {})[param] = value
    return out


def check_output_path(path: Path | None, force: bool) -> None:
    if path is None:
        return
    if path.exists() and not force:
        raise CliError(f'{path} exists; pass --force to overwrite it')
    if not path.parent.exists():
        raise CliError(f'directory {path.parent} does not exist')


def _cmd_plant(args: argparse.Namespace) -> int:
    from fmfc_ros.model.vehicle import load_vehicle, load_world
    from sim_node.checks import plant_checks

    checks = plant_checks(load_vehicle(), load_world())
    width = max(len(c.name) for c in checks)
    print(f'{"check":<{width}}  {"simulated":>14}  {"expected":>14}  {"error":>10}  unit')
    for c in checks:
        print(f'{c.name:<{width}}  {c.simulated:>14.9f}  {c.expected:>14.9f}  {c.error:>10.2e}  {c.unit}')
    return 0


def run_spec_from_args(args: argparse.Namespace):
    from fmfc_ros.engine.flight import RunSpec

    overrides = parse_overrides(args.set or [])
    if args.noise:
        overrides.setdefault('sim_node', {})['odometry_noise.enabled'] = True
    if args.seed is not None:
        overrides.setdefault('sim_node', {})['odometry_noise.seed'] = args.seed
    if args.graph is not None and not Path(args.graph).is_file():
        raise CliError(f'graph file {args.graph} not found')
    return RunSpec(controller=args.controller, trajectory=args.trajectory, scenario=args.scenario,
                   duration_s=args.duration, graph_path=args.graph, overrides=overrides)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from fmfc_ros.engine.flight import EXTERNAL_TRAJECTORY, CommandDelayError, OutageError, simulate
    from fmfc_ros.reproduction.plots import plot_tracking
    from fmfc_ros.engine.series import write_series

    if args.trajectory == EXTERNAL_TRAJECTORY:
        raise CliError('--trajectory external needs the node graph (fmfc launch): in-process '
                       'nothing sends references; choose a trajectory of config/trajectories.yaml')
    series_path = Path(args.series) if args.series else None
    plot_path = Path(args.plot) if args.plot else None
    check_output_path(series_path, args.force)
    check_output_path(plot_path, args.force)
    if series_path is not None and series_path.suffix not in ('.csv', '.parquet'):
        raise CliError(f'--series {series_path}: the file must end in .csv or .parquet')
    if plot_path is not None and plot_path.suffix != '.png':
        raise CliError(f'--plot {plot_path}: the file must end in .png')
    spec = run_spec_from_args(args)
    spec = replace(spec, record=bool(series_path or plot_path),
                   command_delay_s=args.command_delay_ms / 1e3,
                   odometry_outages=tuple(parse_outage(text) for text in args.odometry_outage or ()))
    try:
        result = simulate(spec)
    except CommandDelayError as exc:
        raise CliError(f'--command-delay-ms {args.command_delay_ms:g}: {exc}') from None
    except OutageError as exc:
        raise CliError(f'--odometry-outage: {exc}') from None
    summary = result.summary().as_dict()
    if series_path is not None:
        write_series(series_path, result.series)
    if plot_path is not None:
        names = result.names
        plot_tracking([(names['controller'], result.series)], plot_path,
                      f'{names["controller"]} on {names["trajectory"]}, scenario {names["scenario"]}')
    if args.json:
        print(json.dumps(summary))
    else:
        print(format_summary(summary))
    if result.end_reason:
        print(f'fmfc simulate: the run ended early: {result.end_reason}; the figures above '
              'cover the run up to then', file=sys.stderr)
        return 3
    return 0


def parse_outage(text: str) -> tuple[float, float]:
    """``START:END`` (seconds of sim time) for ``--odometry-outage``."""
    start, sep, end = text.partition(':')
    try:
        if not sep:
            raise ValueError
        return float(start), float(end)
    except ValueError:
        raise CliError(f'--odometry-outage {text!r}: expected START:END in seconds of sim time, '
                       'e.g. 10:11.5') from None


def format_summary(s: dict[str, Any]) -> str:
    rms = ' '.join(f'{v:.4f}' for v in s['rms_error_m'])
    worst = ' '.join(f'{v:.4f}' for v in s['max_abs_error_m'])
    lines = [
        f"{s['controller']} on {s['trajectory']}, scenario {s['scenario']}: "
        f"{s['sim_s']:.2f} s simulated in {s['wall_s']:.2f} s "
        f"({s['real_time_factor']:.0f}x real time)",
        f"ISE                    {s['ise']:.4f} m^2 s",
        f"ISCI                   {s['isci']:.1f} N^2 s",
        f"RMS error (x y z)      {rms} m",
        f"max |error| (x y z)    {worst} m",
    ]
    if s.get('rejected_inputs'):
        lines.append(f"rejected inputs        {s['rejected_inputs']}")
    return '\n'.join(lines)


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
                         extra_trajectories=tuple(args.held_out or ()))
    out = Path(args.out) if args.out else Path('runs') / ('table-engine' if args.engine else 'table')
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
    from fmfc_ros.reproduction.studies import robustness_markdown, run_robustness
    from fmfc_ros.reproduction.paper import CONTROLLERS
    if args.seeds < 2:
        raise CliError('--seeds must be at least 2 (a spread needs two runs)')
    check_controllers(args.controllers)
    controllers = tuple(args.controllers or CONTROLLERS)
    progress = _study_progress(len(controllers) * args.seeds, 'runs')
    specs, results, rows = run_robustness(args.seeds, scheduler=args.scheduler, jobs=args.jobs,
                                          duration_s=args.duration, controllers=controllers,
                                          progress=progress)
    text = robustness_markdown(rows)
    files = _write_outputs(Path(args.out) if args.out else None, 'robustness', text,
                           {'rows': rows, 'runs': results})
    print(json.dumps(rows) if args.json else text)
    if files:
        print('written: ' + ', '.join(map(str, files)), file=sys.stderr)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.studies import SWEEPS, run_sweep, sweep_markdown, sweep_plot
    from fmfc_ros.reproduction.paper import CONTROLLERS
    values = tuple(args.values) if args.values else SWEEPS[args.kind]['values']
    check_controllers(args.controllers)
    controllers = tuple(args.controllers or CONTROLLERS)
    progress = _study_progress(len(controllers) * len(values), 'runs')
    rows = run_sweep(args.kind, values, scheduler=args.scheduler, jobs=args.jobs,
                     duration_s=args.duration, controllers=controllers, progress=progress)
    text = sweep_markdown(args.kind, rows)
    out = Path(args.out) if args.out else None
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
    controllers = tuple(args.controllers or ('fipd',))
    for name in controllers:
        if name not in TUNED_CONTROLLERS:
            raise CliError(f'--controllers: {name!r} has no tuning grid; grids: '
                           f'{", ".join(TUNED_CONTROLLERS)}')
    progress = _study_progress(tuning_run_count(controllers), 'runs')
    rows, parts = [], []
    for controller in controllers:
        mine = run_full_tuning(scheduler=args.scheduler, jobs=args.jobs, duration_s=args.duration,
                               progress=progress, controller=controller)
        rows += mine
        for group in GROUPS:
            group_rows = [r for r in mine if r['group'] == group]
            parts.append(f'{controller}, {group} axes, best of {len(group_rows)}:\n\n'
                         + tuning_markdown(group_rows))
        parts.append(f'{controller}: tuned overrides (position_controller): '
                     + json.dumps(tuned_overrides(mine, anchored=controller == 'fipd')))
    text = '\n\n'.join(parts)
    _write_outputs(Path(args.out) if args.out else None, 'tuning', text, rows)
    print(json.dumps(rows) if args.json else text)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from fmfc_ros.reproduction.report import run_report
    out = Path(args.out)
    if not out.parent.is_dir():
        raise CliError(f'directory {out.parent} does not exist')
    readme = Path(args.readme) if args.readme else None
    path = run_report(out, Path(args.runs), quick=args.quick, jobs=args.jobs,
                      scheduler=args.scheduler, readme=readme)
    print(f'written: {path} and its figures in {path.parent / "figures"}')
    return 0


def default_run_directory(controller: str, trajectory: str, scenario: str) -> Path:
    from datetime import datetime, timezone
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S.%fZ')
    return Path('runs') / f'{stamp}-{controller}-{trajectory}-{scenario}'


def prepare_run_directory(path: Path, force: bool) -> Path:
    if path.exists():
        if not force:
            raise CliError(f'output directory {path} exists; pass --force to reuse it or choose '
                           'another with --out')
        if not path.is_dir():
            raise CliError(f'output path {path} exists and is not a directory')
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f'cannot create output directory {path}: {exc.strerror}') from exc
    if not os.access(path, os.W_OK):
        raise CliError(f'output directory {path} is not writable')
    return path


def foxglove_address(text: str | None) -> tuple[str, int] | None:
    """``--foxglove [HOST:]PORT`` as (host, port), defaults from config/foxglove.yaml."""
    if text is None:
        return None
    from fmfc_ros.foxglove.rules import AddressError, parse_address
    from fmfc_ros.graph.node_types import node_type
    defaults = node_type('foxglove_bridge').defaults()
    try:
        return parse_address(text, defaults['host'], defaults['port'])
    except AddressError as exc:
        raise CliError(f'--foxglove {exc}') from None


def graph_options(args: argparse.Namespace, quiet: bool, keep_lines: bool = False):
    from fmfc_ros.runtime.graph_run import GraphOptions
    return GraphOptions(mode=args.mode, real_time_factor=args.real_time_factor,
                        foxglove=foxglove_address(getattr(args, 'foxglove', None)),
                        namespace=args.namespace, domain_id=args.domain_id,
                        record=not args.no_bag, bag_path=Path(args.bag) if args.bag else None,
                        force=args.force, rt_priority=args.rt_priority,
                        spawn=getattr(args, 'spawn', 'fork'),
                        output=None if quiet else sys.stdout, keep_lines=keep_lines)


def prepare_graph_run(args: argparse.Namespace, out: Path, quiet: bool, keep_lines: bool = False):
    """The graph run for ``args`` (not started)."""
    from fmfc_ros.runtime.graph_run import GraphRun
    return GraphRun(run_spec_from_args(args), out, graph_options(args, quiet, keep_lines))


def _cmd_launch(args: argparse.Namespace) -> int:
    from fmfc_ros.engine.flight import node_parameters, run_names
    from fmfc_ros.runtime.graph_run import GraphRunError
    if not 0 <= args.rt_priority <= 99:
        raise CliError(f'--rt-priority {args.rt_priority}: must be 0 (normal scheduling) or 1-99')
    from fmfc_ros.runtime.domains import MAX_DOMAIN_ID
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise CliError(f'--domain-id {args.domain_id}: must be 0-{MAX_DOMAIN_ID} (Fast DDS has '
                       'no ports for a larger one)')
    foxglove_address(args.foxglove)   # refused before any output directory is made
    if args.out:
        out = Path(args.out)
    else:
        names = run_names(node_parameters(run_spec_from_args(args)))
        out = default_run_directory(names['controller'], names['trajectory'], names['scenario'])
    prepare_run_directory(out, args.force)
    run = prepare_graph_run(args, out, args.quiet)
    if run.options.foxglove is not None:
        from fmfc_ros.foxglove.rules import websocket_url
        print(f'fmfc launch: Foxglove: open a connection to {websocket_url(*run.options.foxglove)} '
              '(docs/foxglove.md; layout config/foxglove_layout.json)', file=sys.stderr, flush=True)
    run.start()
    result = run.wait()
    if result.interrupted:
        print(f'fmfc launch: stopped; outputs in {out}', file=sys.stderr)
        return 0
    try:
        summary = run.summary(result)
    except GraphRunError as exc:
        print(f'fmfc launch: {exc}', file=sys.stderr)
        return 1
    report = summary.as_dict()
    if report['dropped']:
        print(f'fmfc launch: warning: the recorder missed messages the simulator published: '
              f'{report["dropped"]}', file=sys.stderr)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{summary.controller} on {summary.trajectory}, scenario {summary.scenario} "
              f"(node graph, {summary.mode}): {summary.sim_s:.2f} s in {summary.wall_s:.1f} s wall")
        print(f"ISE   {summary.ise:.4f} m^2 s")
        print(f"ISCI  {summary.isci:.1f} N^2 s")
        print(f'outputs in {out}' + (f'; bag {summary.bag}' if summary.bag else ''))
    if summary.end_reason:
        print(f"fmfc launch: the run ended early: {summary.end_reason}; the figures above "
              'cover the run up to then', file=sys.stderr)
        return 3
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from fmfc_ros.entry import run
    from fmfc_ros.executables import EXECUTABLES
    nodes = [name for name in EXECUTABLES if name != 'fmfc']
    if args.name not in nodes:
        raise CliError(f'unknown node {args.name!r}; nodes: {", ".join(sorted(nodes))}')
    return run(args.name, [args.name, *args.ros_args])


def _cmd_params(args: argparse.Namespace) -> int:
    from fmfc_ros.graph.parameter_docs import markdown
    text = markdown()
    if args.output:
        Path(args.output).write_text(text)
    else:
        print(text)
    return 0


def _cmd_foxglove_layout(args: argparse.Namespace) -> int:
    from fmfc_ros.foxglove.layout import layout_text
    text = layout_text(args.namespace)
    if args.output:
        Path(args.output).write_text(text)
    else:
        print(text, end='')
    return 0


def _add_run_options(p: argparse.ArgumentParser, engine: bool = True) -> None:
    from fmfc_ros.control.registry import position_controller_names
    p.add_argument('--controller', default=None, choices=position_controller_names(),
                   help='position controller, built-in or plugin (default: controller_type in '
                        'config/controllers.yaml)')
    p.add_argument('--trajectory', default=None,
                   help='trajectory from config/trajectories.yaml (default: the trajectory '
                        "generator's, config/trajectories.yaml)"
                   + ('' if engine else "; 'external': no generator, fly the references your "
                      'own nodes send (docs/external_reference.md)'))
    p.add_argument('--scenario', default=None,
                   help="scenario from config/scenarios.yaml (default: sim_node's, config/sim.yaml)")
    p.add_argument('--duration', type=float, default=None,
                   help='seconds to fly (default: the trajectory duration)')
    p.add_argument('--noise', action='store_true', help='enable odometry noise')
    p.add_argument('--seed', type=int, default=None, help='odometry noise seed')
    p.add_argument('--graph', default=None, help='graph file (default: config/graph.yaml)')
    p.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override one node parameter (repeatable); NODE is the node name')


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='fmfc', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    plant = sub.add_parser('plant', help='open-loop plant checks against closed-form physics')
    plant.set_defaults(func=_cmd_plant)

    sim = sub.add_parser('simulate', help='fly one run with the in-process engine')
    _add_run_options(sim)
    sim.add_argument('--json', action='store_true', help='print one JSON object')
    sim.add_argument('--series', metavar='FILE', help='write the time series (.csv or .parquet)')
    sim.add_argument('--plot', metavar='FILE.png', help='write a figure like the paper\'s 9 and 10')
    sim.add_argument('--force', action='store_true', help='overwrite existing output files')
    sim.add_argument('--odometry-outage', action='append', metavar='START:END',
                     help='the position controller gets no odometry from START to END s of sim '
                          'time (its failsafe flies, as over a graph whose odometry link fails); '
                          'repeatable')
    sim.add_argument('--command-delay-ms', type=float, default=0.0, metavar='MS',
                     help='rotor commands take effect this long after their odometry, as '
                          'over a real-time graph (default 0: lockstep)')
    sim.set_defaults(func=_cmd_simulate)

    launch = sub.add_parser('launch', help='run the node graph as separate processes over DDS')
    _add_run_options(launch, engine=False)
    launch.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                        help='lockstep (deterministic, as fast as DDS allows) or real time')
    launch.add_argument('--rt-priority', type=int, default=20, metavar='N',
                        help='realtime mode: SCHED_FIFO priority (1-99) of the simulator and '
                             'the controllers, where permitted; 0 for normal scheduling '
                             '(default 20)')
    launch.add_argument('--real-time-factor', type=float, default=None,
                        help='realtime mode: sim seconds per wall second')
    launch.add_argument('--namespace', default='hummingbird')
    launch.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID for this graph, 0-232 (default: the '
                             'environment\'s)')
    launch.add_argument('--out', default=None, help='output directory (default: runs/<time>-...)')
    launch.add_argument('--force', action='store_true', help='reuse an existing output directory')
    launch.add_argument('--bag', default=None, metavar='DIR',
                        help='where the recorder writes the bag (default: OUT/bag)')
    launch.add_argument('--no-bag', action='store_true', help='record no bag')
    launch.add_argument('--foxglove', nargs='?', const='', default=None, metavar='[HOST:]PORT',
                        help='serve the flight live to Foxglove on ws://HOST:PORT (default '
                             '127.0.0.1:8765, config/foxglove.yaml; docs/foxglove.md)')
    launch.add_argument('--json', action='store_true', help='print one JSON object')
    launch.add_argument('--quiet', action='store_true', help='do not stream the nodes\' logs')
    launch.add_argument('--spawn', default='fork', choices=('fork', 'exec'),
                        help='fork: each node a process forked from the launcher once it has '
                             'imported rclpy and numba (the default: start-up costs a '
                             'fraction of the CPU); exec: each node started as its own '
                             'executable')
    launch.set_defaults(func=_cmd_launch)

    run = sub.add_parser('run', help='run one node: fmfc run NAME [--ros-args ...]')
    run.add_argument('name', help='sim_node, trajectory_generator, position_controller, '
                     'attitude_controller, metrics_recorder or foxglove_bridge')
    run.add_argument('ros_args', nargs=argparse.REMAINDER, help='arguments for the node')
    run.set_defaults(func=_cmd_run)

    params = sub.add_parser('params', help='every node\'s parameters as Markdown')
    params.add_argument('--markdown', action='store_true', help='(the only format)')
    params.add_argument('--output', metavar='FILE', help='write to FILE (docs/parameters.md)')
    params.set_defaults(func=_cmd_params)

    layout = sub.add_parser('foxglove-layout', help='the Foxglove layout of a live flight '
                            '(config/foxglove_layout.json, docs/foxglove.md)')
    layout.add_argument('--namespace', default='hummingbird')
    layout.add_argument('--output', metavar='FILE', help='write to FILE instead of stdout')
    layout.set_defaults(func=_cmd_foxglove_layout)

    from fmfc_ros.cli.bag import add_bag_commands
    add_bag_commands(sub)

    def pool_options(p):
        p.add_argument('--controllers', nargs='+', help="position controllers (default: the "
                       "paper's three; plugins too)")
        p.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                       help='local worker processes (default: the core count)')
        p.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                       help='run on this Dask distributed scheduler instead')
        p.add_argument('--duration', type=float, default=None, help='seconds per run')
        p.add_argument('--out', default=None, help='directory for .md/.json (and .png) results')
        p.add_argument('--json', action='store_true', help='print JSON')

    study = sub.add_parser('study', help='robustness: noise and wind seeds, mean and spread')
    study.add_argument('--seeds', type=int, default=10, help='seeds per controller (default 10)')
    pool_options(study)
    study.set_defaults(func=_cmd_study)

    sweep = sub.add_parser('sweep', help='ISE against payload mass or wind mean speed')
    sweep.add_argument('kind', choices=('payload', 'wind'))
    sweep.add_argument('--values', type=float, nargs='+', help='swept values (kg or m/s)')
    pool_options(sweep)
    sweep.set_defaults(func=_cmd_sweep)

    tune = sub.add_parser('tune', help='the sweep behind the fuzzy scaling factors')
    pool_options(tune)
    tune.set_defaults(func=_cmd_tune)

    report = sub.add_parser('report', help='reproduce everything and write docs/results.md')
    report.add_argument('--out', default='docs/results.md', help='the Markdown report to write')
    report.add_argument('--runs', default='runs/report',
                        help='directory for the node-graph runs and bags (reused if complete)')
    report.add_argument('--readme', default='README.md',
                        help="the README whose headline block is rewritten ('' for none)")
    report.add_argument('--quick', action='store_true',
                        help='a reduced report (short runs, fewer cases, no tuning)')
    report.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    report.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                        help='run the in-process studies on this Dask scheduler')
    report.set_defaults(func=_cmd_report)

    table = sub.add_parser('table', help="the paper's protocol (Table 5) beside its values")
    table.add_argument('--engine', action='store_true',
                       help='fly the runs in-process instead of over the node graph')
    table.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                       help='runs in parallel (default: the core count)')
    table.add_argument('--out', default=None,
                       help='directory for the runs, their bags and table.md/csv '
                       '(default runs/table); finished runs found there are reused')
    table.add_argument('--scenarios', nargs='+', help='square scenarios (default: all four)')
    table.add_argument('--controllers', nargs='+', help='controllers (default: all three)')
    table.add_argument('--duration', type=float, default=None,
                       help='seconds per run (default: each trajectory\'s duration)')
    table.add_argument('--no-aggressive', action='store_true',
                       help='skip the aggressive trajectory')
    table.add_argument('--held-out', nargs='+', metavar='TRAJECTORY',
                       help='also fly these trajectories (nominal and wind), e.g. circle helix')
    table.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                       help='with --engine: run on this Dask scheduler')
    table.add_argument('--json', action='store_true', help='print the per-run objects as JSON')
    table.set_defaults(func=_cmd_table)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    parser = build_parser()
    args = parser.parse_args(argv)
    from fmfc_ros.bag.writer import BagError
    from fmfc_ros.params.files import ParameterError
    from fmfc_ros.runtime import stop
    # The commands that start ROS processes or nodes stop them in order on SIGINT/SIGTERM
    # (they poll fmfc_ros.runtime.stop); the others are interrupted where they stand. Both exit 0.
    polls = args.command in ('launch', 'run') or getattr(args, 'bag_command', None) == 'play'
    try:
        if polls:
            return args.func(args)
        with stop.raising():
            return args.func(args)
    except (CliError, ParameterError, BagError) as exc:
        print(f'fmfc {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader of our output went away (`fmfc ... | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
