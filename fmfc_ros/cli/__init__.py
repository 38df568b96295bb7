"""``fmfc``: the project's entry script (there is no ros2 CLI or launch in the pip world).

Each command group registers its sub-commands (``add_parsers``) and holds their handlers,
which call what they drive: ``simulate`` (plant, simulate), ``launch`` (launch, run),
``params`` (params, foxglove-layout), ``bag`` (bag ...) and ``studies`` (study, sweep,
tune, report, table); ``common`` holds what several share, ``options`` how every value
of the command line is checked before anything runs (and the dry-run hook). Errors in
parameters, files or options print one line naming the problem and exit 2, never a
traceback.
"""
from __future__ import annotations

import argparse
import os
import sys

from fmfc_ros.cli.common import EXIT_USAGE, CliError, parse_overrides, run_spec_from_args
from fmfc_ros.cli import launch, params, simulate, studies
from fmfc_ros.cli.launch import prepare_graph_run, prepare_run_directory


def build_parser() -> argparse.ArgumentParser:
    from fmfc_ros.cli.options import Parser
    parser = Parser(prog='fmfc', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    from fmfc_ros.cli.bag import add_bag_commands
    # In this order in `fmfc --help`.
    for add_parsers in (simulate.add_parsers, launch.add_parsers, params.add_parsers,
                        add_bag_commands, studies.add_parsers):
        add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    parser = build_parser()
    args = parser.parse_args(argv)
    from fmfc_ros.bag.writer import BagError
    from fmfc_ros.cli.options import DryRun, one_line, report_dry_run
    from fmfc_ros.params.files import ParameterError
    from fmfc_ros.runtime import stop
    command = ' '.join(filter(None, (args.command, getattr(args, 'bag_command', None))))
    # The commands that start ROS processes or nodes stop them in order on SIGINT/SIGTERM
    # (they poll fmfc_ros.runtime.stop); the others are interrupted where they stand. Both exit 0.
    polls = args.command in ('launch', 'run') or getattr(args, 'bag_command', None) == 'play'
    try:
        if polls:
            return args.func(args)
        with stop.raising():
            return args.func(args)
    except DryRun:
        return report_dry_run(command)
    except (CliError, ParameterError, BagError) as exc:
        print(f'fmfc {command}: error: {one_line(str(exc))}', file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader of our output went away (`fmfc ... | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        # A path of the command line that cannot be read or written (permissions, a full
        # disk): the user's to fix, in one line.
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'fmfc {command}: error: {one_line(where + (exc.strerror or str(exc)))}',
              file=sys.stderr)
        return EXIT_USAGE


__all__ = ['EXIT_USAGE', 'CliError', 'build_parser', 'main', 'parse_overrides',
           'prepare_graph_run', 'prepare_run_directory', 'run_spec_from_args']
