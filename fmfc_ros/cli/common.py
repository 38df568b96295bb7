"""What several command groups of ``fmfc`` share: the user error and its exit code (from
``options``), the ``--set`` overrides, and the options of one run (``simulate`` and
``launch``)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import yaml

from fmfc_ros.cli import options
from fmfc_ros.cli.options import EXIT_USAGE, CliError

__all__ = ['EXIT_USAGE', 'CliError', 'add_run_options', 'check_run_spec', 'parse_overrides',
           'run_spec_from_args']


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


def run_spec_from_args(args: argparse.Namespace):
    """The run ``args`` ask for (``add_run_options``); the overrides are checked by
    ``check_run_spec`` against the graph the command flies."""
    from fmfc_ros.graph.run_spec import RunSpec

    overrides = parse_overrides(args.set or [])
    if args.noise:
        overrides.setdefault('sim_node', {})['odometry_noise.enabled'] = True
    if args.seed is not None:
        overrides.setdefault('sim_node', {})['odometry_noise.seed'] = args.seed
    if args.graph is not None and not Path(args.graph).is_file():
        raise CliError(f'graph file {args.graph} not found')
    return RunSpec(controller=args.controller, trajectory=args.trajectory, scenario=args.scenario,
                   duration_s=args.duration, graph_path=args.graph, overrides=overrides,
                   vehicle=args.vehicle, nominal_vehicle=args.nominal_vehicle)


def vehicle_option(text: str) -> str:
    """``--vehicle``/``--nominal-vehicle``: a packaged airframe or a vehicle file, checked
    (and the file's contents validated) before anything runs."""
    from fmfc_ros.model.vehicle import load_vehicle, vehicle_file
    from fmfc_ros.params.files import ParameterError
    try:
        load_vehicle([vehicle_file(text, 'vehicle')])
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_vehicle_options(p: argparse.ArgumentParser, nominal: bool = True) -> None:
    """``--vehicle`` (and ``--nominal-vehicle``): the airframe every node models."""
    from fmfc_ros.model.vehicle import vehicle_names
    p.add_argument('--vehicle', default=None, type=vehicle_option, metavar='NAME',
                   help=f'airframe: {", ".join(vehicle_names())} (config/vehicles/) or a vehicle '
                        'file (default: vehicle_name in config/vehicle.yaml)')
    if nominal:
        p.add_argument('--nominal-vehicle', default=None, type=vehicle_option, metavar='NAME',
                       help="the controllers' model of the vehicle, when it is to differ from "
                            "--vehicle's (a model mismatch on purpose; the attitude "
                            'controller needs the same rotor count)')


def check_run_spec(args: argparse.Namespace, spec, graph) -> None:
    """Refuse what would change nothing or silently fall back on a default: an override
    naming a node ``graph`` does not run or a parameter its node does not declare (with
    the closest names), a value out of its Spec's range, ``--seed`` without noise."""
    from fmfc_ros.graph.overrides import check_overrides
    from fmfc_ros.graph.run_spec import graph_parameters
    check_overrides(graph, spec.overrides, '--set')
    if args.seed is not None and not graph_parameters(graph, spec)['sim_node'][
            'odometry_noise.enabled']:
        raise CliError(f'--seed {args.seed} has no effect: odometry noise is off (add --noise, '
                       'or --set sim_node.odometry_noise.enabled=true)')


def add_run_options(p: argparse.ArgumentParser, engine: bool = True) -> None:
    """The options of one run (read by ``run_spec_from_args``); ``engine``: for the
    in-process engine (``simulate``) rather than the node graph (``launch``)."""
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
    p.add_argument('--duration', type=options.DURATION, default=None,
                   help='seconds to fly (default: the trajectory duration)')
    p.add_argument('--noise', action='store_true', help='enable odometry noise')
    p.add_argument('--seed', type=options.NOISE_SEED, default=None,
                   help='odometry noise seed (with --noise)')
    p.add_argument('--graph', default=None, help='graph file (default: config/graph.yaml)')
    add_vehicle_options(p)
    p.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override one node parameter (repeatable); NODE is the node name')


def add_fleet_options(p: argparse.ArgumentParser) -> None:
    """``--fleet FILE`` / ``--vehicles N``: many vehicles in one world (docs/fleet.md)."""
    fleet = p.add_mutually_exclusive_group()
    fleet.add_argument('--fleet', metavar='FILE', default=None,
                       help='fly the vehicles of a fleet file (docs/fleet.md), each under its '
                            'own namespace with its own controllers')
    fleet.add_argument('--vehicles', type=options.VEHICLES, default=None, metavar='N',
                       help='fly N vehicles of the run\'s airframe, <airframe>_0 .. '
                            '<airframe>_{N-1}, on a grid (config/fleet.yaml)')


def fleet_from_args(args: argparse.Namespace, spec):
    """The fleet ``--fleet`` or ``--vehicles`` names, checked against ``spec`` (CliError
    naming the entry and the rule), or None for one vehicle."""
    from fmfc_ros.graph.fleet import check_fleet, load_fleet, shorthand_fleet
    from fmfc_ros.params.files import ParameterError
    if args.fleet is None and args.vehicles is None:
        return None
    try:
        fleet = (load_fleet(args.fleet) if args.fleet is not None
                 else shorthand_fleet(args.vehicles, spec.vehicle))
        check_fleet(fleet, spec)
    except ParameterError as exc:
        raise CliError(str(exc)) from None
    return fleet
