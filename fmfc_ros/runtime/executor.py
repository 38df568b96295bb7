"""The executor every process spins, and spinning until a condition or a stop.

``FMFC_EXECUTOR=events`` (default): rclpy's EventsExecutor, which halves the lockstep
round trip here (docs/graph.md, "Executors and speed"); it is driven by ``spin_once`` only, since
its ``spin()`` busy-loops without delivering messages across processes in this build of
the wheels (docs/graph.md). ``single``: the SingleThreadedExecutor. The
MultiThreadedExecutor is far too slow for lockstep here (under 10 round trips/s).

A process that runs several nodes (``runtime.container``) has one executor for them all
(``for_the_process``): a ``Spinner`` spins that one, so the simulator's loop, waiting in
it, takes every composed node's callbacks too.
"""
from __future__ import annotations

import contextlib
import os
import time
from typing import Callable, Iterator

import rclpy

from fmfc_ros.params.files import ParameterError
from fmfc_ros.runtime import stop

EXECUTORS = ('events', 'single')


def make_executor():
    """The executor ``FMFC_EXECUTOR`` names (see the module docstring)."""
    kind = os.environ.get('FMFC_EXECUTOR', 'events')
    if kind not in EXECUTORS:
        raise ParameterError(f'FMFC_EXECUTOR={kind!r}; accepted: {", ".join(EXECUTORS)}')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


#: The executor of a container's nodes while it runs (``for_the_process``), else None.
_process_executor: list = []


@contextlib.contextmanager
def for_the_process(executor) -> Iterator[None]:
    """Within this block every ``Spinner`` spins ``executor`` (a container's one)."""
    _process_executor.append(executor)
    try:
        yield
    finally:
        _process_executor.remove(executor)


def running() -> bool:
    """No stop requested and rclpy still up."""
    return not stop.requested() and rclpy.ok()


def spin_until_stopped(node) -> None:
    """A node's whole life: its callbacks until SIGINT or SIGTERM."""
    executor = make_executor()
    executor.add_node(node)
    try:
        while running():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.remove_node(node)


class Spinner:
    """One node's executor, spun until a condition holds (the simulator's loops); in a
    container, the process's executor (``for_the_process``), which holds every node."""

    #: Longest single wait, so that a stop is seen within it.
    POLL_S = 0.1

    def __init__(self, node) -> None:
        self.executor = _process_executor[-1] if _process_executor else make_executor()
        self.executor.add_node(node)

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until ``done()`` (True), ``timeout_s`` of wall time or a stop (``done()``)."""
        deadline = time.monotonic() + timeout_s
        while not done():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0 or not running():
                return done()
            self.executor.spin_once(timeout_sec=min(remaining, self.POLL_S))
        return True

    def spin_ready(self, count: int) -> None:
        """Take up to ``count`` callbacks that are ready now, without waiting."""
        for _ in range(count):
            self.executor.spin_once(timeout_sec=0.0)
