"""Every command-line value checked before anything runs, the same way for every command.

- **A value of one option** is checked by its argparse ``type``: ``from_spec(get_spec)``
  parses the text as the kind of the ``Spec`` that option sets (the Spec of the node
  parameter, or of the library argument, it becomes: one source of truth for its type
  and range, e.g. ``--duration`` is sim_node's ``duration_s`` with 0 excluded) and
  refuses it with the Spec's accepted range; ``finite_float``, ``ros_namespace`` and
  ``scheduler_address`` check the options that set no parameter. A new option is
  validated by declaring it with one of these as its ``type``.
- **Options together** (an output path that exists, a flag that would do nothing) are
  checked by the command before it starts anything: ``output_file``,
  ``output_directory`` and ``CliError``.
- **An error** is one line on stderr and exit code 2 (``Parser.error`` for argparse's own,
  ``fmfc_ros.cli.main`` for the rest), never a traceback.
- **The dry-run hook**: with ``FMFC_DRY_RUN=1`` in the environment, every command that
  flies runs or starts processes (``simulate``, ``launch``, ``run``, ``table``, ``study``,
  ``sweep``, ``tune``, ``report``, ``bag play``) stops at ``stop_before_running`` once
  all its checks have passed and exits 0 with one line saying so; the other commands
  (cheap ones) run as usual. ``test/test_cli_fuzz.py`` drives every command so.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

from fmfc_ros.params.spec import Spec

EXIT_USAGE = 2


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""

#: The environment variable of the dry-run hook.
DRY_RUN_ENV = 'FMFC_DRY_RUN'


class DryRun(Exception):
    """Raised by ``stop_before_running`` under ``FMFC_DRY_RUN``; ``main`` exits 0."""


def stop_before_running() -> None:
    """The dry-run hook: call it after the last check and before the first run, process
    or output file of a command."""
    if os.environ.get(DRY_RUN_ENV, '') not in ('', '0'):
        raise DryRun()


def one_line(text: str) -> str:
    """``text`` on one line: the line breaks a user's value may carry, escaped."""
    return text.replace('\r', '\\r').replace('\n', '\\n')


class Parser(argparse.ArgumentParser):
    """argparse's parser with its errors on one line (no usage block), exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f'{self.prog}: error: {one_line(message)}\n')


def _shown(text: str) -> str:
    return repr(text) if not text or text != text.strip() or len(text) > 40 else text


def from_spec(get_spec: Callable[[], Spec], **changes: Any) -> Callable[[str], Any]:
    """An argparse ``type``: the text as a value of ``get_spec()`` (with ``changes``, e.g.
    ``low_open=True``), refused with its accepted values. ``get_spec`` is called when a
    value is given (the Spec's module is imported only then)."""

    def parse(text: str) -> Any:
        spec = get_spec()
        if changes:
            spec = replace(spec, **changes)
        value: Any = text
        try:
            if spec.kind == 'int':
                value = int(text)
            elif spec.kind == 'float':
                value = float(text)
        except ValueError:
            what = 'an integer' if spec.kind == 'int' else 'a number'
            raise argparse.ArgumentTypeError(
                f'{_shown(text)} is not {what}; accepted: {spec.accepted()}') from None
        reason = spec.refusal(value)
        if reason:
            raise argparse.ArgumentTypeError(f'{_shown(text)} {reason}; accepted: '
                                             f'{spec.accepted()}')
        return value

    parse.__name__ = 'value'
    return parse


def finite_float(text: str) -> float:
    """An argparse ``type``: a finite number (its range is its consumer's to check)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{_shown(text)} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{_shown(text)} is not a finite number')
    return value


_TOKEN = r'[A-Za-z_][A-Za-z0-9_]*'
_NAMESPACE = re.compile(rf'/?(?:{_TOKEN}(?:/{_TOKEN})*)?')


def ros_namespace(text: str) -> str:
    """An argparse ``type``: a ROS namespace (``hummingbird``, ``/a/b``; '' or ``/``: the
    root namespace), as the nodes' names would be refused by rcl after they started."""
    if not _NAMESPACE.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f'{_shown(text)} is not a ROS namespace; accepted: names of letters, digits and '
            "underscores (not starting with a digit) separated by '/', or '' for the root")
    return text.strip('/')


def node_names(text: str) -> tuple[str, ...]:
    """An argparse ``type``: node names separated by commas (``sim_node,metrics_recorder``),
    each a ROS name token or, for one vehicle of a fleet, ``<vehicle>/<node>``, none twice;
    whether the graph runs them is the command's check."""
    names = tuple(part.strip() for part in text.split(','))
    bad = next((name for name in names
                if not re.fullmatch(rf'(?:{_TOKEN}/)?{_TOKEN}', name)), None)
    if bad is not None:
        raise argparse.ArgumentTypeError(
            f'{_shown(text)}: {_shown(bad)} is not a node name; accepted: node names '
            '(letters, digits and underscores, not starting with a digit; a fleet\'s vehicle '
            'as <vehicle>/<node>) separated by commas')
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise argparse.ArgumentTypeError(f'{_shown(text)} names {", ".join(twice)} twice')
    return names


_ADDRESS = re.compile(r'(?:[a-z][a-z0-9+.-]*://)?[^\s/]+(?::[0-9]{1,5})?')


def scheduler_address(text: str) -> str:
    """An argparse ``type``: a Dask scheduler address, ``[tcp://]HOST[:PORT]``."""
    if not _ADDRESS.fullmatch(text) or not text.isascii():
        raise argparse.ArgumentTypeError(f'{_shown(text)} is not a scheduler address; '
                                         'accepted: [tcp://]HOST[:PORT]')
    return text


def output_file(option: str, path: Path | None, force: bool) -> None:
    """Refuse an output file that exists (unless ``force``), is a directory, or whose
    directory does not exist."""
    if path is None:
        return
    if path.is_dir():
        raise CliError(f'{option} {path} is a directory; give a file name')
    if path.exists() and not force:
        raise CliError(f'{path} exists; pass --force to overwrite it')
    if not path.parent.is_dir():
        raise CliError(f'directory {path.parent} does not exist')


def output_directory(option: str, path: Path | None) -> None:
    """Refuse an output directory that exists as something else, or that cannot be made
    because one of its parents is a file."""
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise CliError(f'{option} {path} exists and is not a directory')
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise CliError(f'{option} {path}: {parent} is not a directory')
            break


def report_dry_run(command: str) -> int:
    print(f'fmfc {command}: dry run ({DRY_RUN_ENV}): every check passed; nothing was run',
          file=sys.stderr)
    return 0


# -- the options' types, each from the Spec of what it sets ------------------------------
def _named(specs, name: str) -> Spec:
    return next(spec for spec in specs if spec.name == name)


def _run_spec(name: str) -> Spec:
    from sim_node.stepping import RUN_SPECS
    return _named(RUN_SPECS, name)


def _noise_seed() -> Spec:
    from sim_node.sensors import NOISE_SPECS
    return _named(NOISE_SPECS, 'seed')


def _jobs() -> Spec:
    from fmfc_ros.engine.batch import JOBS_SPEC
    return JOBS_SPEC


def _seeds() -> Spec:
    from fmfc_ros.reproduction.studies import SEEDS_SPEC
    return SEEDS_SPEC


def _rt_priority() -> Spec:
    from fmfc_ros.runtime.graph_run import RT_PRIORITY_SPEC
    return RT_PRIORITY_SPEC


def _domain_id() -> Spec:
    from fmfc_ros.runtime.domains import DOMAIN_ID_SPEC
    return DOMAIN_ID_SPEC


def _rate() -> Spec:
    from fmfc_ros.bag.selection import RATE_SPEC
    return RATE_SPEC


def _vehicles() -> Spec:
    from fmfc_ros.graph.fleet import VEHICLES_SPEC
    return VEHICLES_SPEC


def _wait() -> Spec:
    from fmfc_ros.bag.selection import WAIT_SPEC
    return WAIT_SPEC


#: ``--duration``: sim_node's ``duration_s``, but 0 (run until stopped) is no duration.
DURATION = from_spec(lambda: _run_spec('duration_s'), low_open=True)
REAL_TIME_FACTOR = from_spec(lambda: _run_spec('real_time_factor'))
NOISE_SEED = from_spec(_noise_seed)
JOBS = from_spec(_jobs)
SEEDS = from_spec(_seeds)
RT_PRIORITY = from_spec(_rt_priority)
DOMAIN_ID = from_spec(_domain_id)
PLAY_RATE = from_spec(_rate)
WAIT_S = from_spec(_wait)
VEHICLES = from_spec(_vehicles)
