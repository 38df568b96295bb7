"""Several of the package's nodes in one process, as a ROS 2 component container runs its
components: one rclpy context, one executor (``runtime.executor.make_executor``,
single-threaded), each node with its own name, namespace, parameters and remaps.

``run_container`` is ``runtime.process.run_node`` for a set of ``Member`` s: the same start
(params files checked, shared-memory heal, Fast DDS profile, ``rclpy.init`` without
rclpy's signal handlers, the start watch), the same stop and the same teardown watch.
Each member is built within ``runtime.node.built_with`` its own ``--ros-args`` (and
``use_global_arguments=False``, as rclcpp's component manager gives its components: the
container's own command line names no node), while the process's executor is the one
every ``Spinner`` spins (``runtime.executor.for_the_process``). Then:

- a member with a ``loop`` (the simulator) runs it; the loop spins the process's executor,
  so every other member's callbacks run inside it (lockstep's messages flow while the
  simulator waits for each step's command); without one, the executor spins until
  SIGINT or SIGTERM;
- then each member with a ``drain`` (the recorder) takes what is still in flight, as its
  own process does after its stop;
- then every member's ``shutdown`` hook (files written), and under the teardown watch
  each is removed from the executor and destroyed, and rclpy shut down.

Messages between the members still go through the rmw layer and Fast DDS (rclpy has no
intra-process path), serialised as between processes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from fmfc_ros.runtime.process import check_params_files, run_ros_process


@dataclass(frozen=True)
class Member:
    """One node of a container."""

    executable: str
    #: Builds the node (no arguments: ``built_with`` gives it its own).
    factory: Callable[[], Any]
    #: The node's ``--ros-args ...`` (name, namespace, params files, remaps).
    ros_args: tuple[str, ...] = ()
    #: The node's own loop, spinning the process's executor (the simulator's ``run``).
    loop: Callable[[Any], None] | None = None
    #: After the loop or the stop: ``drain(node, executor)`` (the recorder's).
    drain: Callable[[Any, Any], None] | None = None


class Composed:
    """The built members, their executor, and which one runs the loop."""

    def __init__(self, program: str, members: list[Member]) -> None:
        self.program = program
        self.members = members
        self.nodes: list[Any] = []
        self.executor = None

    def build(self) -> 'Composed':
        from fmfc_ros.runtime.executor import for_the_process, make_executor
        from fmfc_ros.runtime.node import built_with
        self.executor = make_executor()
        try:
            with for_the_process(self.executor):
                for member in self.members:
                    with built_with(cli_args=list(member.ros_args), use_global_arguments=False):
                        node = member.factory()
                    self.nodes.append(node)
                    self.executor.add_node(node)
        except BaseException:
            # A member refused its configuration: those built are finished and destroyed
            # (a recorder's bag begun is closed), as a process that failed would be.
            try:
                self.finish()
            finally:
                self.destroy()
            raise
        return self

    def get_name(self) -> str:
        """Who a run-time failure comes from: the loop's node (the simulator's lockstep)."""
        for member, node in zip(self.members, self.nodes):
            if member.loop is not None:
                return node.get_name()
        return self.program

    def work(self) -> None:
        from fmfc_ros.runtime.executor import running
        looping = [(m, n) for m, n in zip(self.members, self.nodes) if m.loop is not None]
        try:
            if looping:
                member, node = looping[0]
                member.loop(node)
            else:
                while running():
                    self.executor.spin_once(timeout_sec=0.1)
        finally:
            for member, node in zip(self.members, self.nodes):
                if member.drain is not None:
                    member.drain(node, self.executor)

    def finish(self) -> None:
        """Every member's ``shutdown`` hook, even when one of them fails."""
        failure = None
        for node in self.nodes:
            try:
                node.shutdown()
            except Exception as exc:   # the others' files are written all the same
                failure = failure or exc
        if failure is not None:
            raise failure

    def destroy(self) -> None:
        for node in reversed(self.nodes):
            if self.executor is not None:
                self.executor.remove_node(node)
            node.destroy_node()
        self.nodes = []


def check_members(members: list[Member]) -> None:
    """At least one member, and at most one with a loop (ValueError: one line)."""
    if not members:
        raise ValueError('no node to run')
    loops = [m.executable for m in members if m.loop is not None]
    if len(loops) > 1:
        raise ValueError(f'one loop per container (the simulator\'s), got {len(loops)}: '
                         f'{", ".join(loops)}')


def run_container(program: str, members: list[Member],
                  errors: tuple[type[BaseException], ...] = ()) -> int:
    """Run ``members`` in this process (see the module docstring); exit codes as
    ``run_node``'s (2: a configuration refused, 1: a run-time failure, 0: done or
    stopped)."""
    check_members(members)

    def prepare() -> None:
        for member in members:
            check_params_files(member.ros_args)

    return run_ros_process(program, lambda: Composed(program, members).build(),
                           lambda composed: composed.work(), [program],
                           finish=lambda composed: composed.finish(),
                           destroy=lambda composed: composed.destroy(),
                           errors=errors, prepare=prepare)
