"""Which of a graph's nodes share a process (``fmfc launch --compose``), as ROS 2
composition puts components into one container: plain data, no ROS.

- ``none``: every node its own process (the default).
- ``vehicle``: each vehicle's own nodes (``VEHICLE_EXECUTABLES``) in one process per
  namespace; the simulator, the recorder and the bridge stay separate.
- ``all``: every node of the graph in one process.

A ``Container`` is one such process: the container program (``CONTAINER_EXECUTABLE``,
``fmfc_ros.nodes.container``) with each member's own arguments, the ones its own process
would have had (name, namespace, params files, remaps), so that the nodes, topics and
parameters are the same either way. ``executables_of`` says which node executables a
process runs (a node launch runs one).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from fmfc_ros.graph.file import NodeLaunch
from fmfc_ros.params.files import ParameterError

COMPOSE_MODES = ('none', 'vehicle', 'all')
#: The nodes that belong to one vehicle (under its namespace), composed by ``vehicle``.
VEHICLE_EXECUTABLES = ('trajectory_generator', 'position_controller', 'attitude_controller')
#: The program that runs a container's nodes (``ros2 run fmfc_ros fmfc_container``).
CONTAINER_EXECUTABLE = 'fmfc_container'
#: Ends one member's ``--ros-args`` on the container's command line (rcl's own end mark).
END_OF_MEMBER = '--'


@dataclass(frozen=True)
class Container:
    """One process running several of the graph's nodes."""

    name: str
    members: tuple[NodeLaunch, ...]

    @property
    def executable(self) -> str:
        return CONTAINER_EXECUTABLE

    @property
    def key(self) -> str:
        """The process's key in a run (its log lines), as a node's (``NodeLaunch.key``)."""
        return self.name

    @property
    def executables(self) -> tuple[str, ...]:
        return tuple(m.executable for m in self.members)

    @property
    def launch_prefix(self) -> tuple[str, ...]:
        """The launch-prefix most of its members have (a tie: the earliest member's), so
        that a container of the control loop's nodes runs under the loop's scheduling."""
        prefixes = [m.launch_prefix for m in self.members]
        return max(prefixes, key=lambda p: (prefixes.count(p), -prefixes.index(p)))

    def arguments(self, params_dir: Path,
                  extra: Mapping[str, Mapping[str, Any]]) -> list[str]:
        """The container's command-line arguments: each member's executable, then its own
        ``--ros-args`` (its inline values written to ``params_dir`` as its own process's
        would be, ``extra`` by node key), then ``--``."""
        args: list[str] = []
        for member in self.members:
            inline = member.write_inline_parameters(params_dir, extra.get(member.key))
            args += [member.executable, *member.ros_arguments(inline), END_OF_MEMBER]
        return args


def executables_of(launch: NodeLaunch | Container) -> tuple[str, ...]:
    """The node executables one process of a launch runs."""
    return launch.executables if isinstance(launch, Container) else (launch.executable,)


def check_compose_mode(mode: str) -> str:
    if mode not in COMPOSE_MODES:
        raise ParameterError(f'compose {mode!r}; accepted: {", ".join(COMPOSE_MODES)}')
    return mode


def _namespace_name(namespace: str) -> str:
    return namespace.strip('/').replace('/', '_') or 'root'


def compose(nodes: Iterable[NodeLaunch], mode: str) -> list[NodeLaunch | Container]:
    """The processes of a graph's ``nodes`` under ``mode`` (see the module docstring), in
    the graph's order (a container where its first member was); a group of one node
    stays a plain node process."""
    check_compose_mode(mode)
    nodes = list(nodes)
    if mode == 'none':
        return nodes
    if mode == 'all':
        groups = {'graph': nodes}
    else:
        groups = {}
        for node in nodes:
            if node.executable in VEHICLE_EXECUTABLES:
                groups.setdefault(f'{_namespace_name(node.namespace)}_vehicle', []).append(node)
    first_of = {id(members[0]): Container(f'{name}_container', tuple(members))
                for name, members in groups.items() if len(members) > 1}
    grouped = {id(m) for members in groups.values() if len(members) > 1 for m in members}
    out: list[NodeLaunch | Container] = []
    for node in nodes:
        if id(node) in first_of:
            out.append(first_of[id(node)])
        elif id(node) not in grouped:
            out.append(node)
    return out


def parse_container_arguments(argv: list[str]) -> list[tuple[str, list[str]]]:
    """The container's command line (``arguments``' form: ``EXECUTABLE [--ros-args ...]
    -- EXECUTABLE ...``) as (executable, its ROS arguments); a last member may leave out
    its ``--``. Raises ValueError with one line for anything else."""
    members: list[tuple[str, list[str]]] = []
    i = 0
    while i < len(argv):
        name = argv[i]
        if name.startswith('-'):
            raise ValueError(f'expected a node executable, got {name!r}; usage: EXECUTABLE '
                             '[--ros-args ARGS] -- [EXECUTABLE [--ros-args ARGS] --] ...')
        i += 1
        args: list[str] = []
        if i < len(argv) and argv[i] == '--ros-args':
            while i < len(argv) and argv[i] != END_OF_MEMBER:
                args.append(argv[i])
                i += 1
        if i < len(argv) and argv[i] == END_OF_MEMBER:
            i += 1
        elif i < len(argv):
            raise ValueError(f'after {name!r}: expected --ros-args or {END_OF_MEMBER!r}, '
                             f'got {argv[i]!r}')
        members.append((name, args))
    if not members:
        raise ValueError('no node to run; usage: EXECUTABLE [--ros-args ARGS] -- ...')
    return members
