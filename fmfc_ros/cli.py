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
    from fmfc_ros.vehicle import load_vehicle, load_world
    from sim_node.checks import plant_checks

    checks = plant_checks(load_vehicle(), load_world())
    width = max(len(c.name) for c in checks)
    print(f'{"check":<{width}}  {"simulated":>14}  {"expected":>14}  {"error":>10}  unit')
    for c in checks:
        print(f'{c.name:<{width}}  {c.simulated:>14.9f}  {c.expected:>14.9f}  {c.error:>10.2e}  {c.unit}')
    return 0


def run_spec_from_args(args: argparse.Namespace):
    from fmfc_ros.engine import RunSpec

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

    from fmfc_ros.engine import simulate
    from fmfc_ros.plots import plot_tracking
    from fmfc_ros.timeseries import write_series

    series_path = Path(args.series) if args.series else None
    plot_path = Path(args.plot) if args.plot else None
    check_output_path(series_path, args.force)
    check_output_path(plot_path, args.force)
    if series_path is not None and series_path.suffix not in ('.csv', '.parquet'):
        raise CliError(f'--series {series_path}: the file must end in .csv or .parquet')
    if plot_path is not None and plot_path.suffix != '.png':
        raise CliError(f'--plot {plot_path}: the file must end in .png')
    spec = run_spec_from_args(args)
    spec = replace(spec, record=bool(series_path or plot_path))
    result = simulate(spec)
    summary = result.summary()
    if series_path is not None:
        write_series(series_path, result.series)
    if plot_path is not None:
        plot_tracking([(spec.controller, result.series)], plot_path,
                      f'{spec.controller} on {spec.trajectory}, scenario {spec.scenario}')
    if args.json:
        print(json.dumps(summary))
    else:
        print(format_summary(summary))
    return 0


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
    from fmfc_ros.table import markdown_table, protocol_runs, run_engine

    if not args.engine:
        raise CliError('only --engine (in-process) tables exist so far')
    results = run_engine(protocol_runs(), workers=args.jobs)
    if args.json:
        print(json.dumps(results))
        return 0
    print('Square (Table 5), ISE (m^2 s) / ISCI (N^2 s), in-process engine:')
    print(markdown_table(results, 'square'))
    print()
    print('Aggressive trajectory (Sec. 5.3):')
    print(markdown_table(results, 'aggressive'))
    return 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('--controller', default='fipd', choices=('fipd', 'ipd', 'fuzzy_pid'),
                   help='position controller (default: fipd)')
    p.add_argument('--trajectory', default='square',
                   help='trajectory from config/trajectories.yaml (default: square)')
    p.add_argument('--scenario', default='nominal',
                   help='scenario from config/scenarios.yaml (default: nominal)')
    p.add_argument('--duration', type=float, default=None,
                   help='seconds to fly (default: the trajectory duration)')
    p.add_argument('--noise', action='store_true', help='enable odometry noise')
    p.add_argument('--seed', type=int, default=None, help='odometry noise seed')
    p.add_argument('--graph', default=None, help='graph file (default: config/graph.yaml)')
    p.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override one node parameter (repeatable)')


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
    sim.set_defaults(func=_cmd_simulate)

    table = sub.add_parser('table', help="the paper's protocol (Table 5) beside its values")
    table.add_argument('--engine', action='store_true', help='fly the runs in-process')
    table.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                       help='runs in parallel (default: the core count)')
    table.add_argument('--json', action='store_true', help='print the per-run objects as JSON')
    table.set_defaults(func=_cmd_table)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    parser = build_parser()
    args = parser.parse_args(argv)
    from fmfc_ros.paramfile import ParameterError
    try:
        return args.func(args)
    except (CliError, ParameterError) as exc:
        print(f'fmfc {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
