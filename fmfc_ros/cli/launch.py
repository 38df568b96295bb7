"""``fmfc launch`` (the node graph as separate processes over DDS) and ``fmfc run`` (one
node)."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from fmfc_ros.cli import options
from fmfc_ros.cli.common import (CliError, add_fleet_options, add_run_options, check_run_spec,
                                 fleet_from_args, run_spec_from_args)
from fmfc_ros.graph.composition import COMPOSE_MODES


def default_run_directory(controller: str, trajectory: str, scenario: str) -> Path:
    from datetime import datetime, timezone
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S.%fZ')
    return Path('runs') / f'{stamp}-{controller}-{trajectory}-{scenario}'


def check_run_directory(path: Path, force: bool) -> None:
    """Refuse an output directory that exists (unless ``force``) or cannot be one."""
    if path.exists():
        if not force:
            raise CliError(f'output directory {path} exists; pass --force to reuse it or choose '
                           'another with --out')
        if not path.is_dir():
            raise CliError(f'output path {path} exists and is not a directory')
    options.output_directory('--out', path)


def prepare_run_directory(path: Path, force: bool) -> Path:
    check_run_directory(path, force)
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


def check_nodes_here(args: argparse.Namespace, graph, fleet=None) -> None:
    """``--nodes``: nodes the graph runs (in a fleet also ``<vehicle>/<node>``: one
    vehicle's); the simulator and the recorder on the same host (the run's summary is the
    recorder's file, read beside the simulator's statistics); no option that only a node
    left to another host would use (docs/distributed.md)."""
    if args.nodes is None:
        return
    known = [n.name for n in graph.nodes]
    vehicles = fleet.names if fleet is not None else ()

    def node_name(name: str) -> str:
        vehicle, _, node = name.rpartition('/')
        return node if vehicle and vehicle in vehicles else name
    unknown = [name for name in args.nodes if node_name(name) not in known]
    if unknown:
        raise CliError(f'--nodes {unknown[0]}: the graph runs no node of that name; nodes: '
                       f'{", ".join(known)}' + (f' (one vehicle\'s: <vehicle>/<node>, vehicles '
                                               f'{", ".join(vehicles)})' if vehicles else ''))
    here = {graph.node(node_name(name)).executable for name in args.nodes}
    if ('sim_node' in here) != ('metrics_recorder' in here):
        raise CliError('--nodes: sim_node and metrics_recorder run on the same host (the '
                       "run's summary is the recorder's, read beside the simulator's "
                       'statistics): name both or neither')
    if args.json and 'sim_node' not in here:
        raise CliError('--json prints the run\'s results, which only the host that runs '
                       'sim_node has: leave it out here')
    if (args.bag or args.no_bag) and 'metrics_recorder' not in here:
        raise CliError(f'{"--bag" if args.bag else "--no-bag"} applies to metrics_recorder, '
                       'which --nodes leaves to another host')
    if args.foxglove is not None and 'foxglove_bridge' not in here:
        raise CliError('--foxglove starts foxglove_bridge, which --nodes leaves out: add '
                       'foxglove_bridge to --nodes')


def graph_options(args: argparse.Namespace, quiet: bool, keep_lines: bool = False):
    from fmfc_ros.nodes.programs import NODE_EXECUTABLES
    from fmfc_ros.runtime.graph_run import GraphOptions
    from fmfc_ros.runtime.programs import Programs
    return GraphOptions(mode=args.mode, real_time_factor=args.real_time_factor,
                        foxglove=foxglove_address(getattr(args, 'foxglove', None)),
                        foxglove_control=getattr(args, 'foxglove_control', False),
                        namespace=args.namespace, domain_id=args.domain_id,
                        record=not args.no_bag, bag_path=Path(args.bag) if args.bag else None,
                        force=args.force, rt_priority=args.rt_priority,
                        spawn=getattr(args, 'spawn', 'fork'), programs=Programs(NODE_EXECUTABLES),
                        compose=getattr(args, 'compose', 'none'),
                        nodes=getattr(args, 'nodes', None),
                        output=None if quiet else sys.stdout, keep_lines=keep_lines)


def prepare_graph_run(args: argparse.Namespace, out: Path, quiet: bool, keep_lines: bool = False):
    """The graph run for ``args`` (not started)."""
    from fmfc_ros.runtime.graph_run import GraphRun
    spec = run_spec_from_args(args)
    return GraphRun(spec, out, graph_options(args, quiet, keep_lines),
                    fleet=fleet_from_args(args, spec))


def _cmd_launch(args: argparse.Namespace) -> int:
    from fmfc_ros.graph.run_spec import graph_parameters, run_names
    from fmfc_ros.runtime.graph_run import GraphRun, GraphRunError, run_graph
    # Everything is checked before any output directory is made or any process starts.
    foxglove_address(args.foxglove)
    if args.foxglove_control and args.foxglove is None:
        raise CliError('--foxglove-control needs --foxglove [HOST:]PORT (the bridge it applies to)')
    if args.real_time_factor is not None and args.mode != 'realtime':
        raise CliError(f'--real-time-factor {args.real_time_factor:g} applies to --mode realtime '
                       'only (lockstep runs as fast as the nodes answer)')
    spec = run_spec_from_args(args)
    graph_options_ = graph_options(args, args.quiet)
    graph = run_graph(spec, graph_options_)
    check_run_spec(args, spec, graph)
    fleet = fleet_from_args(args, spec)
    if fleet is not None and spec.external_reference:
        raise CliError('--trajectory external: a fleet flies trajectories of '
                       'config/trajectories.yaml')
    check_nodes_here(args, graph, fleet)
    if args.out:
        out = Path(args.out)
    else:
        names = run_names(graph_parameters(graph, spec))
        out = default_run_directory(names['controller'], names['trajectory'], names['scenario'])
    check_run_directory(out, args.force)
    if args.bag:
        bag = Path(args.bag)
        if bag.exists() and not args.force:
            raise CliError(f'--bag {bag} exists; pass --force to overwrite it')
        options.output_directory('--bag', bag)
    options.stop_before_running()
    prepare_run_directory(out, args.force)
    run = GraphRun(spec, out, graph_options_, fleet=fleet)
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
    # One vehicle's summary, or a fleet's (each vehicle's figures and drops).
    dropped = (report['dropped'] if fleet is None else
               {t: n for s in report['vehicles'].values() for t, n in s['dropped'].items()})
    if dropped:
        print(f'fmfc launch: warning: the recorder missed messages the simulator published: '
              f'{dropped}', file=sys.stderr)
    if args.json:
        print(json.dumps(report))
    else:
        if fleet is not None:
            print(format_fleet(report, f'node graph, {summary.mode}'))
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


def format_fleet(report: dict, how: str) -> str:
    """A fleet's summary (``FleetSummary.as_dict()``) as a table, one row per vehicle."""
    rows = report['vehicles']
    width = max(len(name) for name in rows)
    lines = [f'{len(rows)} vehicles ({how}): {report["sim_s"]:.2f} s in {report["wall_s"]:.1f} s wall',
             f'{"vehicle":<{width}}  {"airframe":<11} {"controller":<10} {"trajectory":<10} '
             f'{"ISE m^2 s":>10} {"ISCI N^2 s":>11}']
    for name, s in rows.items():
        lines.append(f'{name:<{width}}  {s["vehicle"]:<11} {s["controller"]:<10} '
                     f'{s["trajectory"]:<10} {s["ise"]:>10.4f} {s["isci"]:>11.1f}')
    return '\n'.join(lines)


def _cmd_run(args: argparse.Namespace) -> int:
    from fmfc_ros.nodes.programs import NODE_EXECUTABLES
    from fmfc_ros.runtime.process import run_program
    if args.name not in NODE_EXECUTABLES:
        raise CliError(f'unknown node {args.name!r}; nodes: {", ".join(sorted(NODE_EXECUTABLES))}')
    options.stop_before_running()   # the node checks its own --ros-args as it starts
    return run_program(NODE_EXECUTABLES[args.name], [args.name, *args.ros_args])


def _add_launch_parser(sub) -> None:
    launch = sub.add_parser('launch', help='run the node graph as separate processes over DDS')
    add_run_options(launch, engine=False)
    add_fleet_options(launch)
    launch.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                        help='lockstep (deterministic, as fast as DDS allows) or real time')
    launch.add_argument('--rt-priority', type=options.RT_PRIORITY, default=20, metavar='N',
                        help='realtime mode: SCHED_FIFO priority (1-99) of the simulator and '
                             'the controllers, where permitted; 0 for normal scheduling '
                             '(default 20)')
    launch.add_argument('--real-time-factor', type=options.REAL_TIME_FACTOR, default=None,
                        help='realtime mode: sim seconds per wall second')
    launch.add_argument('--namespace', type=options.ros_namespace, default='hummingbird',
                        help="the graph's namespace ('' for the root)")
    launch.add_argument('--domain-id', type=options.DOMAIN_ID, default=None,
                        help='ROS_DOMAIN_ID for this graph, 0-232 (default: the '
                             'environment\'s)')
    launch.add_argument('--nodes', type=options.node_names, default=None, metavar='NAME,...',
                        help='start only these nodes of the graph here (e.g. '
                             'sim_node,metrics_recorder), the others on another host on the '
                             'same domain (docs/distributed.md); without sim_node it runs '
                             'until stopped (Ctrl-C)')
    launch.add_argument('--out', default=None, help='output directory (default: runs/<time>-...)')
    launch.add_argument('--force', action='store_true', help='reuse an existing output directory')
    bag = launch.add_mutually_exclusive_group()
    bag.add_argument('--bag', default=None, metavar='DIR',
                     help='where the recorder writes the bag (default: OUT/bag)')
    bag.add_argument('--no-bag', action='store_true', help='record no bag')
    launch.add_argument('--foxglove', nargs='?', const='', default=None, metavar='[HOST:]PORT',
                        help='serve the flight live to Foxglove on ws://HOST:PORT (default '
                             '127.0.0.1:8765, config/foxglove.yaml; docs/foxglove.md); on an '
                             'address other than loopback, clients may watch only')
    launch.add_argument('--foxglove-control', action='store_true',
                        help='let Foxglove clients steer (publish set points, set the position '
                             'controller\'s parameters) on any address, not only on loopback '
                             '(docs/security.md)')
    launch.add_argument('--json', action='store_true', help='print one JSON object')
    launch.add_argument('--quiet', action='store_true', help='do not stream the nodes\' logs')
    launch.add_argument('--spawn', default='fork', choices=('fork', 'exec'),
                        help='fork: each node a process forked from the launcher once it has '
                             'imported rclpy and numba (the default: start-up costs a '
                             'fraction of the CPU); exec: each node started as its own '
                             'executable')
    launch.add_argument('--compose', default='none', choices=COMPOSE_MODES,
                        help='none: each node its own process (the default); vehicle: each '
                             "vehicle's trajectory generator and controllers in one process "
                             'per namespace; all: every node in one process, one executor '
                             '(fmfc_container; docs/graph.md, "Composition")')
    launch.set_defaults(func=_cmd_launch)


def add_parsers(sub) -> None:
    """``launch`` and ``run``."""
    _add_launch_parser(sub)
    run = sub.add_parser('run', help='run one node: fmfc run NAME [--ros-args ...]')
    run.add_argument('name', help='sim_node, trajectory_generator, position_controller, '
                     'attitude_controller, metrics_recorder or foxglove_bridge; '
                     'fmfc_container runs several in one process (docs/graph.md, "Composition")')
    run.add_argument('ros_args', nargs=argparse.REMAINDER, help='arguments for the node')
    run.set_defaults(func=_cmd_run)
