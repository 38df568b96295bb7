"""``fmfc``: the project's entry script (there is no ros2 CLI or launch in the pip world).

Sub-commands are registered here and implemented next to what they drive.
"""
from __future__ import annotations

import argparse
import os
import sys


def _cmd_plant(args: argparse.Namespace) -> int:
    from fmfc_ros.vehicle import load_vehicle, load_world
    from sim_node.checks import plant_checks

    checks = plant_checks(load_vehicle(), load_world())
    width = max(len(c.name) for c in checks)
    print(f'{"check":<{width}}  {"simulated":>14}  {"expected":>14}  {"error":>10}  unit')
    for c in checks:
        print(f'{c.name:<{width}}  {c.simulated:>14.9f}  {c.expected:>14.9f}  {c.error:>10.2e}  {c.unit}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='fmfc', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    plant = sub.add_parser('plant', help='open-loop plant checks against closed-form physics')
    plant.set_defaults(func=_cmd_plant)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
