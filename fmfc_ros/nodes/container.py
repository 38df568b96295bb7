"""fmfc_container: any set of the package's nodes in one process, one executor
(``fmfc_ros.runtime.container``), each with the arguments its own process would take::

    ros2 run fmfc_ros fmfc_container \\
        position_controller --ros-args -r __ns:=/hummingbird -p use_sim_time:=true -- \\
        attitude_controller --ros-args -r __ns:=/hummingbird -p use_sim_time:=true --

(``fmfc launch --compose vehicle|all`` starts it so: ``fmfc_ros.graph.composition``.) The
simulator's loop, when it is one of them, spins the nodes; the recorder drains what is in
flight after it, as in its own process.
"""
from __future__ import annotations

import sys

from fmfc_ros.graph.composition import CONTAINER_EXECUTABLE, parse_container_arguments
from fmfc_ros.nodes.attitude_controller import AttitudeControllerNode
from fmfc_ros.nodes.foxglove_bridge import FoxgloveBridgeNode
from fmfc_ros.nodes.metrics_recorder import MetricsRecorderNode, drain
from fmfc_ros.nodes.position_controller import PositionControllerNode
from fmfc_ros.nodes.sim import SimNode
from fmfc_ros.nodes.trajectory_generator import TrajectoryGeneratorNode
from fmfc_ros.runtime.container import Member, check_members, run_container

#: What each node executable is in a container: its class, its loop, its drain.
COMPOSABLE = {
    'sim_node': dict(factory=SimNode, loop=lambda node: node.run()),
    'trajectory_generator': dict(factory=TrajectoryGeneratorNode),
    'position_controller': dict(factory=PositionControllerNode),
    'attitude_controller': dict(factory=AttitudeControllerNode),
    'metrics_recorder': dict(factory=MetricsRecorderNode, drain=drain),
    'foxglove_bridge': dict(factory=FoxgloveBridgeNode),
}


def members_from_arguments(argv: list[str]) -> list[Member]:
    """The container's command line as members (ValueError: one line saying what is wrong)."""
    members = []
    for executable, ros_args in parse_container_arguments(argv):
        if executable not in COMPOSABLE:
            raise ValueError(f'unknown node executable {executable!r}; accepted: '
                             f'{", ".join(COMPOSABLE)}')
        members.append(Member(executable, ros_args=tuple(ros_args), **COMPOSABLE[executable]))
    check_members(members)
    return members


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    try:
        members = members_from_arguments(argv[1:])
    except ValueError as exc:
        print(f'[{CONTAINER_EXECUTABLE}] error: {exc}', file=sys.stderr, flush=True)
        return 2
    return run_container(CONTAINER_EXECUTABLE, members)
