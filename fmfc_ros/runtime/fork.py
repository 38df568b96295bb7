"""Node processes forked from a warmed interpreter (as Android's zygote starts apps).

A node started as its own executable spends up to 4.5 CPU-s before its first step here
(docs/graph.md; benchmarks/bench_startup.py measures a launch both ways): importing rclpy,
numpy and numba, and numba setting its compilation target up the first time a cached
kernel is loaded. ``fmfc launch`` does that once, in its own process, and forks each node
from it: every node is still a process of its own, with its own DDS participant (rclpy is
initialised only in the child), its own process group, environment and arguments, running
the same entry point as the console script. Only the start-up work is shared.

Forking copies only the calling thread, so it is safe only from a process that has no
other thread that could hold a lock the child needs: ``fmfc launch`` forks its initial
nodes before it starts any thread of its own, and never initialises rclpy itself. The
only native threads then are numpy's BLAS pool, which OpenBLAS shuts down around a fork
by itself, and LTTng-UST's listeners (rcl's tracing, loaded with rclpy), which must be
told, as its ``liblttng-ust-fork`` wrapper would: every fork goes through
``ust_before_fork`` and ``ust_after_fork_parent/child`` (``fork``). (Once in a parallel
test run a forked node never came up; a listener holding the library's lock at the fork
is a candidate cause, not shown.)
``fork_safe`` checks that no other Python thread runs and that this process has no DDS
threads; a node started later (a restart) is exec'd. Which modules to warm and what a
child runs come from the caller (``runtime.programs``): the runtime imports no node.
"""
from __future__ import annotations

import ctypes
import importlib
import os
import signal
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path
from typing import Mapping

from fmfc_ros.runtime import stop
from fmfc_ros.runtime.programs import Programs


def thread_names() -> list[str] | None:
    """The kernel's name of each thread of this process (None where /proc is missing)."""
    try:
        return [Path(f'/proc/self/task/{tid}/comm').read_text().strip()
                for tid in os.listdir('/proc/self/task')]
    except OSError:
        return None


def fork_safe() -> bool:
    """No Python thread but this one (the launcher's pumps start after the forks) and no
    DDS in this process: Fast DDS names its threads ``dds.*``, and its shared-memory
    watchdog outlives ``rclpy.shutdown`` (a test process with a probe node, here)."""
    names = thread_names()
    return (threading.active_count() == 1 and names is not None
            and not any(name.startswith('dds.') for name in names))


def warm(programs: Programs, executables: list[str]) -> None:
    """Import what the executables run and set numba's compilation target up, so that the
    children forked afterwards start from there."""
    for name in dict.fromkeys(executables):
        with stop.deferred():
            importlib.import_module(programs.modules[name])
    from fmfc_ros.model import rotation   # numba: imported by the warm-up, not before
    rotation.yaw_quaternion(0.0)   # a cached kernel: the target's one-off set-up


class _UstForkHooks:
    """LTTng-UST's fork hooks (``ust_before_fork`` ...) of every copy loaded here (the
    rcl and rmw wheels each bundle one)."""

    def __init__(self) -> None:
        self.libs = []
        try:
            maps = Path('/proc/self/maps').read_text().splitlines()
        except OSError:
            return
        paths = {line.split()[-1] for line in maps if '/liblttng-ust-' in line
                 and 'tracepoint' not in line.rsplit('/', 1)[-1]}
        for path in sorted(paths):
            lib = ctypes.CDLL(path)
            if all(hasattr(lib, f) for f in ('ust_before_fork', 'ust_after_fork_parent',
                                             'ust_after_fork_child')):
                self.libs.append(lib)

    def fork(self) -> int:
        # One saved signal mask per copy (a sigset_t is 128 bytes on glibc; room to spare).
        saved = [ctypes.create_string_buffer(1024) for _ in self.libs]
        for lib, mask in zip(self.libs, saved):
            lib.ust_before_fork(mask)
        pid = os.fork()
        for lib, mask in reversed(list(zip(self.libs, saved))):
            (lib.ust_after_fork_child if pid == 0 else lib.ust_after_fork_parent)(mask)
        return pid


_hooks: _UstForkHooks | None = None


def fork() -> int:
    """``os.fork()`` with LTTng-UST's hooks around it (see the module docstring)."""
    global _hooks
    if _hooks is None:
        _hooks = _UstForkHooks()
    return _hooks.fork()


class ForkedProcess:
    """The parts of ``subprocess.Popen`` the launcher uses, for a forked child."""

    def __init__(self, pid: int, stdout) -> None:
        self.pid = pid
        self.stdout = stdout
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(f'pid {self.pid}', timeout)
            time.sleep(0.01)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.returncode is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def fork_node(programs: Programs, executable: str, argv: list[str], env: Mapping[str, str],
              close_fds: list[int]) -> ForkedProcess:
    """Fork a child that runs ``executable``'s entry point (``programs.run``) with ``argv``
    (argv[0] the program) in ``env``, in a new session, its stdout and stderr on a pipe read by the
    returned process's ``stdout``. ``close_fds``: descriptors the child must not keep (the
    other children's pipes)."""
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = fork()
    if pid == 0:   # the child: never returns
        code = 1
        try:
            stop.reset()
            os.setsid()
            os.dup2(write_fd, 1)
            os.dup2(write_fd, 2)
            for fd in (read_fd, write_fd, *close_fds):
                os.close(fd)
            sys.stdout = open(1, 'w', buffering=1, encoding='utf-8', errors='replace', closefd=False)
            sys.stderr = open(2, 'w', buffering=1, encoding='utf-8', errors='replace', closefd=False)
            # What ps, top and pgrep -f show: the node's command, not the launcher's (set
            # before the environment changes: setproctitle takes the space of the
            # original argv and environ strings, which it must still find in place).
            import setproctitle
            setproctitle.setproctitle(' '.join(argv))
            setproctitle.setthreadtitle(Path(argv[0]).name)   # comm, as exec gives it
            os.environ.clear()
            os.environ.update(env)
            sys.argv = list(argv)
            code = programs.run(executable)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:   # what an exec'd interpreter would print, then exit 1
            traceback.print_exc()
            code = 1
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
                ctypes.CDLL(None).fflush(None)   # C stdio (Fast DDS' own output)
            finally:
                os._exit(code)
    os.close(write_fd)
    stdout = os.fdopen(read_fd, 'r', buffering=1, encoding='utf-8', errors='replace')
    return ForkedProcess(pid, stdout)
