"""How every process of the package starts and ends: the one entry of nodes, ``fmfc bag
play`` and the Foxglove bridge alike.

- ``run_program``: a console script's first step (``fmfc_ros.entry``): take SIGINT and
  SIGTERM over before anything slow is imported (``fmfc_ros.runtime.stop``), import the
  program's module whole, run its ``main``; a stop at any point of start-up is exit 0.
- ``run_ros_process``: a process that talks over DDS. Check the ``--params-file`` files,
  heal the shared-memory ports a killed process left (``shm_ports``), give Fast DDS the
  package's profile (``dds_profile``), ``rclpy.init`` without rclpy's signal handlers,
  build the participant's object with stops deferred (built whole or not at all), do its
  work, then shut down in order under the teardown watch (``finish_within``).
  Configuration errors exit 2, ``NodeFailure`` 1, a stop 0.
- ``run_node``: ``run_ros_process`` for a node: build it, spin it until stopped (or its
  own ``work``), call its ``shutdown`` hook (files flushed), destroy it.
"""
from __future__ import annotations

import faulthandler
import importlib
import os
import signal
import sys
from typing import Any, Callable, Iterable, TypeVar

from fmfc_ros.runtime import stop

# Only the standard library and ``stop`` at import: a console script takes the stop
# signals over (run_program) before anything slower is imported.

T = TypeVar('T')

#: Wall time the DDS teardown (destroy_node, rclpy shutdown) may take once the process's
#: files are written. In 2 of 14 fresh-clone suite runs here (2026-12-22) a forked node
#: hung inside rclpy's Node.destroy_node (``destroy_when_not_in_use``, the rcl node
#: itself, after its publishers and subscriptions were gone) past SIGINT and SIGTERM; it
#: did not happen in 137 launches stopped at the end of their flight and 100 SIGINTed in
#: the middle of it (with a gdb watch on every teardown over 2 s), so its cause is not
#: known.
TEARDOWN_TIMEOUT_S = 5.0
#: Between the stack dump and the end of a process whose teardown hung.
TEARDOWN_END_AFTER_DUMP_S = 0.5
#: Wall time a process may take from its start to its participant's object built (rclpy
#: started, parameters declared, kernels warmed) before every thread's stack is printed,
#: once, to its stderr (the run's log): it goes on. Below the simulator's lockstep start
#: timeout (60 s, config/sim.yaml), so that the log of a start that timed out says where
#: the missing node was. Seen once (a fresh-clone suite run, 2026-12-24): a forked
#: attitude_controller printed nothing for 60 s and the lockstep start timed out; where
#: it hung is not known (fork.py names a candidate).
START_STACK_DUMP_S = 40.0


class NodeFailure(RuntimeError):
    """A run-time failure that ends the process with exit code 1 and one clear line."""


def run_program(module_name: str, argv: list[str] | None = None) -> int:
    """Import ``module_name`` and run its ``main(argv)``; a stop signal at any point of
    start-up ends it with exit code 0."""
    stop.install()
    try:
        with stop.raising():
            # Imported whole, the stop deferred to the end of the import: raised inside it
            # (numpy loading its C extensions), it came out as an ImportError with a
            # traceback and exit code 1 (a fresh-clone run, 0.6 s after the start).
            with stop.deferred():
                module = importlib.import_module(module_name)
        return int(module.main(argv) or 0)
    except stop.StopRequested:
        return 0


def run_ros_process(name: str, build: Callable[[], T], work: Callable[[T], Any],
                    args: list[str] | None = None,
                    finish: Callable[[T], None] | None = None,
                    destroy: Callable[[T], None] | None = None,
                    errors: tuple[type[BaseException], ...] = (),
                    prepare: Callable[[], None] | None = None) -> int:
    """Start rclpy (see the module docstring), ``build()`` the participant's object, run
    ``work(obj)``, then ``finish(obj)`` (its files written, stops only flagged) and, under
    the teardown watch, ``destroy(obj)`` and rclpy's shutdown. ``args``: rclpy's
    arguments (``--ros-args ...``; default ``sys.argv``). ``errors``: further exception
    types that are configuration errors (exit 2, one line). ``prepare``: checks that run
    before rclpy starts, within the same stop and error handling."""
    stop.install()
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    from fmfc_ros.params.files import ParameterError
    from fmfc_ros.runtime import shm_ports
    from fmfc_ros.runtime.dds_profile import with_package_profile
    obj = None
    code = 0
    try:
        with stop.raising():
            check_params_files(sys.argv if args is None else args)
            if prepare is not None:
                prepare()
            shm_ports.heal(name)
            with_package_profile(os.environ)   # a process started on its own, as launched
            # The start watch (START_STACK_DUMP_S): faulthandler's own thread, no GIL needed.
            faulthandler.dump_traceback_later(START_STACK_DUMP_S, exit=False, file=sys.stderr)
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            # Built whole, stops deferred: a stop that lands between the end of the
            # constructor and this assignment would leave an object (and the bag a
            # recorder has begun) that nothing shuts down. The stop raises right after.
            with stop.deferred():
                obj = build()
            faulthandler.cancel_dump_traceback_later()
        work(obj)
    except (ParameterError, rclpy_implementation.RCLError, *errors) as exc:
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        code = 2
    except NodeFailure as exc:
        who = obj.get_name() if obj is not None and hasattr(obj, 'get_name') else name
        print(f'[{who}] error: {exc}', file=sys.stderr, flush=True)
        code = 1
    except stop.StopRequested:
        pass
    finally:
        faulthandler.cancel_dump_traceback_later()   # a start that failed or was stopped
        # Outside stop.raising(): a second signal now only sets the flag, so the files
        # are written in full.
        if obj is not None and finish is not None:
            finish(obj)
        teardown = [lambda: destroy(obj)] if obj is not None and destroy is not None else []
        finish_within(TEARDOWN_TIMEOUT_S, teardown + [rclpy.try_shutdown], work_done=code == 0)
    return code


def run_node(factory: Callable[[], Any], args: list[str] | None = None,
             spin: Callable[[Any], None] | None = None) -> int:
    """Every node executable's ``main``: build the node, spin it until SIGINT/SIGTERM or
    the end of its work (``spin``), then its ``shutdown`` hook and ``destroy_node``."""
    from fmfc_ros.runtime.executor import spin_until_stopped
    name = getattr(factory, 'executable', '') or 'node'
    return run_ros_process(name, factory, spin or spin_until_stopped, args,
                           finish=lambda node: node.shutdown(),
                           destroy=lambda node: node.destroy_node())


def finish_within(timeout_s: float, steps: list[Callable[[], Any]], work_done: bool = True) -> None:
    """Run ``steps`` in order; if they take longer than ``timeout_s``, print where they
    hung (every thread's stack) and end the process (its files are already written; peers
    see it leave after the DDS lease): killed by ``stop.TEARDOWN_HUNG_SIGNAL`` when its
    work was done (``fmfc launch`` warns and the run stands), exit code 1 when it was not
    (the failure is not hidden).

    The watches need no GIL (faulthandler's thread, the kernel's timer and default signal
    action): the hang seen in CI is a C++ call that keeps the GIL (rclpy's
    destroy_when_not_in_use), in which a Python timer never ran (a forked attitude
    controller stayed 15 s in it past its 5 s limit, until the launcher killed it). Call
    it from the main thread (it sets a signal disposition)."""
    faulthandler.dump_traceback_later(timeout_s, exit=not work_done, file=sys.stderr)
    previous = None
    if work_done:
        previous = signal.signal(stop.TEARDOWN_HUNG_SIGNAL, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_REAL, timeout_s + TEARDOWN_END_AFTER_DUMP_S)
    try:
        for step in steps:
            step()
    finally:
        if work_done:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(stop.TEARDOWN_HUNG_SIGNAL, previous)
        faulthandler.cancel_dump_traceback_later()


def check_params_files(argv: Iterable[str]) -> None:
    """Refuse ``--params-file`` files that are missing, empty or malformed before rcl reads
    them (rcl takes an empty file or a bare string silently, and a parse error comes out as
    a traceback)."""
    from fmfc_ros.params.files import load_param_file
    argv = list(argv)
    for flag, path in zip(argv, argv[1:]):
        if flag == '--params-file':
            load_param_file(path)


def pool_initializer() -> None:
    """A worker process of a pool (``fmfc table``'s runs): SIGINT and SIGTERM set the stop
    flag the worker polls, as in every other process of the package."""
    stop.install()
