"""Clean stops: SIGINT and SIGTERM end every process of the package with exit code 0 and no
traceback, at any moment of its life (starting, waiting for peers, flying, writing a bag).

- ``install()`` is the first thing every entry point does (``fmfc_ros.entry``, before the
  slow imports of rclpy and numba): from then on both signals set a flag that the spin
  loops poll (``requested()``), so each loop ends where it stands and the node shuts down
  in order (a recorder finishes its bag). rclpy's own handlers are not installed
  (``SignalHandlerOptions.NO``): they would shut the context down under the node's feet.
- While ``raising()`` is active (start-up: parameter checks, kernel compilation) a
  signal raises ``StopRequested`` at once instead, so a long start-up does not delay the
  stop; the entry point turns it into exit code 0.
- ``deferred()`` suspends that within ``raising()`` for what must not be cut in the
  middle: a module's import (an exception raised inside numpy's C-extension import becomes
  an ImportError), a node's construction (a recorder's bag begun but never finished); the
  stop raises right after.
- ``fmfc launch`` starts its children with both signals blocked (a blocked signal stays
  pending across ``exec``); ``install()`` unblocks them once the handler is in place, so
  even a signal sent while the interpreter was still starting is delivered to it.
  (A process started some other way has the default handlers for the first tens of
  milliseconds of interpreter start-up, before any of the package's code runs.)
- ``STACK_SIGNAL`` (SIGUSR1) makes a process that ran ``install()`` print every Python
  thread's stack to stderr and go on (faulthandler): ``fmfc launch`` sends it to a node
  that did not stop after SIGINT, before it escalates, so launch.log shows where it hung.
- ``TEARDOWN_HUNG_SIGNAL`` (SIGALRM) is how a node ends whose work was done (exit code 0
  due) but whose DDS teardown hung (``fmfc_ros.runtime.process.finish_within``): ``fmfc
  launch`` reports it as a warning, not a failure.

No ROS here.
"""
from __future__ import annotations

import contextlib
import faulthandler
import signal
import threading
from typing import Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Asks a process for its threads' stacks (on stderr); it goes on running.
STACK_SIGNAL = signal.SIGUSR1
#: Ends a node whose work was done but whose DDS teardown hung past its limit: the
#: kernel's default action (no GIL needed), so a killed-by-SIGALRM exit means exactly that.
TEARDOWN_HUNG_SIGNAL = signal.SIGALRM


class StopRequested(BaseException):
    """SIGINT or SIGTERM during start-up (a BaseException, so ``except Exception`` in the
    code it interrupts does not swallow it)."""


_state = {'requested': False, 'raising': 0, 'signal': None}


def _handler(signum, frame) -> None:  # noqa: ARG001
    _state['requested'] = True
    _state['signal'] = signum
    if _state['raising']:
        raise StopRequested(signal.Signals(signum).name)


def install() -> None:
    """Take over SIGINT and SIGTERM (main thread only), then let pending ones through."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in STOP_SIGNALS:
        signal.signal(sig, _handler)
    faulthandler.register(STACK_SIGNAL, all_threads=True)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def reset() -> None:
    """Forget any stop and ``raising()`` state (a process forked from another,
    ``fmfc_ros.runtime.fork``, starts afresh)."""
    _state.update(requested=False, raising=0, signal=None)


def requested() -> bool:
    """A stop signal has arrived."""
    return _state['requested']


def request() -> None:
    """Ask for a stop from code (as a signal would)."""
    _state['requested'] = True


def signal_name() -> str | None:
    sig = _state['signal']
    return signal.Signals(sig).name if sig is not None else None


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within this block a stop signal only sets the flag, even inside ``raising()``, so
    what the block writes is written whole (a bag's header and metadata); leaving it, a stop
    that came meanwhile raises ``StopRequested`` if ``raising()`` is active around it."""
    outer = _state['raising']
    _state['raising'] = 0
    try:
        yield
    finally:
        _state['raising'] = outer
    if outer and _state['requested']:
        raise StopRequested(signal_name() or 'stop')


@contextlib.contextmanager
def raising() -> Iterator[None]:
    """Within this block a stop signal raises ``StopRequested`` (and one that came before
    the block raises on entry)."""
    _state['raising'] += 1
    try:
        if _state['requested']:
            raise StopRequested(signal_name() or 'stop')
        yield
    finally:
        _state['raising'] -= 1


@contextlib.contextmanager
def blocked_in_children() -> Iterator[None]:
    """Block both signals in this thread for the duration (processes started in it
    inherit the mask through fork and exec; ``install()`` in the child unblocks them)."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
