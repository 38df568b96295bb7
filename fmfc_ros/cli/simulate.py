"""``fmfc plant`` and ``fmfc simulate``: the in-process plant checks and engine runs."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from fmfc_ros.cli import options
from fmfc_ros.cli.common import (CliError, add_fleet_options, add_run_options, check_run_spec,
                                 fleet_from_args, run_spec_from_args)


def _cmd_plant(args: argparse.Namespace) -> int:
    from fmfc_ros.model.vehicle import load_vehicle, load_world
    from sim_node.checks import plant_checks

    checks = plant_checks(load_vehicle(), load_world())
    width = max(len(c.name) for c in checks)
    print(f'{"check":<{width}}  {"simulated":>14}  {"expected":>14}  {"error":>10}  unit')
    for c in checks:
        print(f'{c.name:<{width}}  {c.simulated:>14.9f}  {c.expected:>14.9f}  {c.error:>10.2e}  {c.unit}')
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from fmfc_ros.graph.run_spec import EXTERNAL_TRAJECTORY

    from fmfc_ros.engine.flight import CommandDelayError, Engine, OutageError
    from fmfc_ros.graph.file import load_graph
    from fmfc_ros.reproduction.plots import plot_tracking
    from fmfc_ros.engine.series import write_series

    if args.trajectory == EXTERNAL_TRAJECTORY:
        raise CliError('--trajectory external needs the node graph (fmfc launch): in-process '
                       'nothing sends references; choose a trajectory of config/trajectories.yaml')
    series_path = Path(args.series) if args.series else None
    plot_path = Path(args.plot) if args.plot else None
    options.output_file('--series', series_path, args.force)
    options.output_file('--plot', plot_path, args.force)
    if series_path is not None and series_path.suffix not in ('.csv', '.parquet'):
        raise CliError(f'--series {series_path}: the file must end in .csv or .parquet')
    if plot_path is not None and plot_path.suffix != '.png':
        raise CliError(f'--plot {plot_path}: the file must end in .png')
    spec = run_spec_from_args(args)
    check_run_spec(args, spec, load_graph(spec.graph_path, spec.graph_args()))
    fleet = fleet_from_args(args, spec)
    if fleet is not None:
        return _simulate_fleet(args, fleet, spec)
    spec = replace(spec, record=bool(series_path or plot_path),
                   command_delay_s=args.command_delay_ms / 1e3,
                   odometry_outages=tuple(parse_outage(text) for text in args.odometry_outage or ()))
    try:
        engine = Engine(spec, warm=False)   # every node's core built: the last checks
    except CommandDelayError as exc:
        raise CliError(f'--command-delay-ms {args.command_delay_ms:g}: {exc}') from None
    except OutageError as exc:
        raise CliError(f'--odometry-outage: {exc}') from None
    options.stop_before_running()
    result = engine.run()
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


def _simulate_fleet(args: argparse.Namespace, fleet, spec) -> int:
    """``fmfc simulate --fleet/--vehicles``: every vehicle in one process
    (``fmfc_ros.engine.fleet``), one line of figures per vehicle."""
    from fmfc_ros.cli.launch import format_fleet
    from fmfc_ros.engine.fleet import FleetEngine
    for option, given in (('--series', args.series), ('--plot', args.plot),
                          ('--odometry-outage', args.odometry_outage),
                          ('--command-delay-ms', args.command_delay_ms)):
        if given:
            raise CliError(f'{option} applies to one vehicle; a fleet (--fleet, --vehicles) '
                           'flies without it')
    engine = FleetEngine(fleet, spec)
    options.stop_before_running()
    result = engine.run()
    report = result.summary().as_dict()
    if args.json:
        print(json.dumps(report))
    else:
        print(format_fleet(report, 'in process'))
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
        f"{s['controller']} on {s['trajectory']}, scenario {s['scenario']}, "
        f"vehicle {s['vehicle']}: "
        f"{s['sim_s']:.2f} s simulated in {s['wall_s']:.2f} s "
        f"({s['real_time_factor']:.0f}x real time)",
        f"ISE                    {s['ise']:.4f} m^2 s",
        f"ISCI                   {s['isci']:.1f} N^2 s",
        f"RMS error (x y z)      {rms} m",
        f"max |error| (x y z)    {worst} m",
    ]
    if s.get('rejected_inputs'):
        lines.append(f"rejected inputs        {s['rejected_inputs']}")
    if s.get('engine_path'):
        reason = s.get('engine_path_reason')
        lines.append(f"engine loop            {s['engine_path']}" + (f' ({reason})' if reason else ''))
    return '\n'.join(lines)


def add_parsers(sub) -> None:
    """``plant`` and ``simulate``."""
    plant = sub.add_parser('plant', help='open-loop plant checks against closed-form physics')
    plant.set_defaults(func=_cmd_plant)

    sim = sub.add_parser('simulate', help='fly one run with the in-process engine')
    add_run_options(sim)
    add_fleet_options(sim)
    sim.add_argument('--json', action='store_true', help='print one JSON object')
    sim.add_argument('--series', metavar='FILE', help='write the time series (.csv or .parquet)')
    sim.add_argument('--plot', metavar='FILE.png', help='write a figure like the paper\'s 9 and 10')
    sim.add_argument('--force', action='store_true', help='overwrite existing output files')
    sim.add_argument('--odometry-outage', action='append', metavar='START:END',
                     help='the position controller gets no odometry from START to END s of sim '
                          'time (its failsafe flies, as over a graph whose odometry link fails); '
                          'repeatable')
    sim.add_argument('--command-delay-ms', type=options.finite_float, default=0.0, metavar='MS',
                     help='rotor commands take effect this long after their odometry, as '
                          'over a real-time graph (default 0: lockstep)')
    sim.set_defaults(func=_cmd_simulate)
