"""``fmfc launch``: start a graph file's nodes as separate OS processes (the pip world has
no ``launch``), stream their logs with node-name prefixes, and stop them cleanly.

The simulator is the node the run depends on: when it exits (its duration is over, or it
failed), or when another node fails by itself (a positive exit code: a crash, or 2 for a
refused configuration), the others are stopped: the simulator first (the source of sim time
and odometry: without it the loop goes quiet), then the recorder, which takes everything
already sent before it writes its files, then the rest. A node killed by a signal is
reported and the run goes on (a lockstep simulator then stops with an error naming it; in
real time the graph keeps flying and a restarted node re-joins). Ctrl-C or SIGTERM stops
everything in the same order. Children run in their own process group, so the terminal's Ctrl-C
reaches only the launcher, which orchestrates the shutdown. A node that did its work but
hung in its DDS teardown ends itself by ``stop.TEARDOWN_HUNG_SIGNAL``: a warning, not a
failed run (docs/graph.md, "Stopping").

Spawning (``spawn``): ``exec`` (the library's default) starts each node's console script;
``fork`` (``fmfc launch``'s default) forks the package's nodes from this process once it
has imported what they run (``fmfc_ros.runtime.fork``: the same entry points, each node still a
process of its own, at a fraction of the start-up CPU). Even then a node with a launch
prefix (``chrt``), another package's executable, a restart, or a launcher that already
runs threads of its own (``fmfc table``'s parallel runs) is exec'd.

Composition (``compose``, ``fmfc_ros.graph.composition``): ``vehicle`` or ``all`` run some
nodes together in one container process (``fmfc_container``); a container is started,
watched and stopped as one node, the simulator's rules applying to the one that runs it.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, TextIO

from fmfc_ros.graph.composition import Container, compose as composed, executables_of
from fmfc_ros.graph.file import Graph, NodeLaunch
from fmfc_ros.runtime import fork as zygote
from fmfc_ros.runtime import stop
from fmfc_ros.runtime.dds_profile import with_package_profile
from fmfc_ros.runtime.programs import Programs

REQUIRED_EXECUTABLE = 'sim_node'
#: Stopped one group after the other, the rest last. The simulator goes first: a recorder
#: stopped while the loop still flew never saw its inputs go quiet, so it drained for its
#: whole limit (10 s) and recorded that much flight after the stop (measured: 10.6 s from
#: Ctrl-C to exit, at 2 cores busy).
STOP_ORDER = ((REQUIRED_EXECUTABLE,), ('metrics_recorder',))
SPAWN_MODES = ('fork', 'exec')


def resolve_executable(name: str) -> str:
    """The console script ``name``: next to this interpreter (venv) or in an ament prefix's
    ``lib/fmfc_ros`` (colcon install)."""
    candidates = [Path(sys.executable).parent / name]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'lib' / 'fmfc_ros' / name)
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return str(path)
    raise FileNotFoundError(f'executable {name!r} not found in {", ".join(map(str, candidates))}')


def fifo_priority_problem(priority: int) -> str | None:
    """Why the loop nodes cannot run under ``chrt --fifo priority`` here, or None.

    Tried, not guessed: root in a container without CAP_SYS_NICE is refused too."""
    chrt = shutil.which('chrt')
    if chrt is None:
        return 'chrt (util-linux) is not installed'
    try:
        done = subprocess.run([chrt, '--fifo', str(priority), 'true'], capture_output=True,
                              text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f'chrt failed: {exc}'
    if done.returncode != 0:
        return (done.stderr.strip().splitlines() or [f'exit code {done.returncode}'])[-1]
    return None


def launch_environment(domain_id: int | None = None) -> dict[str, str]:
    env = with_package_profile(dict(os.environ))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


@dataclass
class RunningNode:
    launch: NodeLaunch | Container
    process: subprocess.Popen | zygote.ForkedProcess
    pump: threading.Thread

    @property
    def name(self) -> str:
        return self.launch.key


@dataclass
class LaunchResult:
    exit_codes: dict[str, int | None]
    required_code: int | None
    interrupted: bool
    wall_s: float
    lines: list[str] = field(default_factory=list)

    @property
    def failed(self) -> dict[str, int]:
        """Nodes that exited with a non-zero code (or were killed), by name; not those
        whose work was done but whose DDS teardown hung (``teardown_hung``)."""
        return {name: code for name, code in self.exit_codes.items()
                if code not in (0, None) and name not in self.teardown_hung}

    @property
    def teardown_hung(self) -> list[str]:
        """Nodes that did their work and wrote their files, then hung in their DDS teardown
        and were ended by their own watch (``fmfc_ros.runtime.process.finish_within``)."""
        return [name for name, code in self.exit_codes.items()
                if code == -stop.TEARDOWN_HUNG_SIGNAL]

    @property
    def ok(self) -> bool:
        return (self.required_code in (0, -stop.TEARDOWN_HUNG_SIGNAL) and not self.interrupted
                and not self.failed)


class GraphProcesses:
    """The processes of one graph run."""

    def __init__(self, graph: Graph, params_dir: Path,
                 extra_params: Mapping[str, Mapping[str, Any]] | None = None,
                 domain_id: int | None = None, output: TextIO | None = sys.stdout,
                 keep_lines: bool = False, log_path: Path | None = None,
                 spawn: str = 'exec', programs: Programs | None = None,
                 compose: str = 'none') -> None:
        if spawn not in SPAWN_MODES:
            raise ValueError(f'spawn {spawn!r}; accepted: {", ".join(SPAWN_MODES)}')
        if spawn == 'fork' and programs is None:
            raise ValueError("spawn 'fork' needs the programs to fork (runtime.programs)")
        self.graph = graph
        #: The processes: the graph's nodes, some composed into containers.
        self.launches = composed(graph.nodes, compose)
        self.spawn = spawn
        #: The package's programs: forked (``fork``) and asked for their stacks on a stop
        #: they ignore (``stop.STACK_SIGNAL``; another program's default action would end it).
        self.programs = programs
        self.params_dir = Path(params_dir)
        self.extra = extra_params or {}
        self.env = launch_environment(domain_id)
        self.output = output
        self.keep_lines = keep_lines
        self.lines: list[str] = []
        # Every node's output, whatever ``output`` is (as ROS 2 keeps launch.log): a run
        # that failed quietly can still be read afterwards.
        self.log = open(log_path, 'a', buffering=1) if log_path is not None else None
        self._lock = threading.Lock()
        self.nodes: dict[str, RunningNode] = {}
        self._interrupted = False

    def command(self, node: NodeLaunch | Container) -> list[str]:
        if isinstance(node, Container):
            return [*node.launch_prefix, resolve_executable(node.executable),
                    *node.arguments(self.params_dir, self.extra)]
        inline = node.write_inline_parameters(self.params_dir, self.extra.get(node.key))
        return [*node.launch_prefix, resolve_executable(node.executable),
                *node.ros_arguments(inline)]

    def _emit(self, line: str) -> None:
        with self._lock:
            if self.keep_lines:
                self.lines.append(line)
            if self.log is not None:
                self.log.write(line + '\n')
            if self.output is not None:
                self.output.write(line + '\n')
                self.output.flush()

    def _pump(self, name: str, stream) -> None:
        for raw in iter(stream.readline, ''):
            self._emit(f'[{name}] {raw.rstrip()}')
        stream.close()

    def start_node(self, node: NodeLaunch) -> RunningNode:
        """Start one node as its own executable (a restart mid-run, or ``exec``)."""
        return self._watch(node, self._exec(node))

    def _exec(self, node: NodeLaunch) -> subprocess.Popen:
        # Started with SIGINT and SIGTERM blocked: a stop sent while its interpreter is still
        # starting stays pending until its entry point takes the signals over
        # (fmfc_ros.runtime.stop), so it too ends the node cleanly.
        with stop.blocked_in_children():
            return subprocess.Popen(self.command(node), env=self.env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, bufsize=1,
                                    start_new_session=True)

    def _fork(self, node: NodeLaunch, others: list[int]) -> zygote.ForkedProcess:
        command = self.command(node)
        with stop.blocked_in_children():
            return zygote.fork_node(self.programs, node.executable, command, self.env, others)

    def _watch(self, node: NodeLaunch, process) -> RunningNode:
        pump = threading.Thread(target=self._pump, args=(node.key, process.stdout), daemon=True)
        pump.start()
        running = RunningNode(node, process, pump)
        self.nodes[node.key] = running
        return running

    def forkable(self, node: NodeLaunch) -> bool:
        return self.spawn == 'fork' and not node.launch_prefix and node.executable in self.programs

    def start(self) -> None:
        """Start every node: the forkable ones forked (while this process has no thread
        but its own), then the pumps that stream their output."""
        ordered = sorted(self.launches, key=lambda n: REQUIRED_EXECUTABLE in executables_of(n))
        forked = [n for n in ordered if self.forkable(n)]
        if forked and zygote.fork_safe():
            zygote.warm(self.programs, [n.executable for n in forked])
        fork = bool(forked) and zygote.fork_safe()   # the warm-up started no thread either
        started = []
        for node in ordered:
            others = [process.stdout.fileno() for _, process in started]
            process = (self._fork(node, others) if fork and self.forkable(node)
                       else self._exec(node))
            started.append((node, process))
        for node, process in started:
            self._watch(node, process)
            how = 'forked' if isinstance(process, zygote.ForkedProcess) else 'exec'
            self._emit(f'[launch] started {node.key} (pid {process.pid}, {how})')

    def required(self) -> RunningNode | None:
        return next((n for n in self.nodes.values()
                     if REQUIRED_EXECUTABLE in executables_of(n.launch)), None)

    def wait(self, timeout_s: float | None = None) -> LaunchResult:
        """Until the simulator exits (or Ctrl-C, or ``timeout_s``), then stop the rest."""
        start = time.monotonic()
        reported: set[str] = set()
        previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            for sig in previous:
                signal.signal(sig, self._on_signal)
        try:
            required = self.required()
            while not (self._interrupted or stop.requested()):
                if required is not None and required.process.poll() is not None:
                    break
                refused = False
                for node in self.nodes.values():
                    code = node.process.poll()
                    if code is not None and node.name not in reported and node is not required:
                        reported.add(node.name)
                        self._emit(f'[launch] {node.name} exited with code {code}')
                        refused = refused or code > 0
                if refused:
                    # It failed by itself (a crash or a refused configuration), unlike a
                    # node killed by a signal, which a real-time graph may fly without.
                    self._emit('[launch] a node failed: stopping the graph')
                    break
                if timeout_s is not None and time.monotonic() - start > timeout_s:
                    self._emit(f'[launch] stopping after {timeout_s:g} s')
                    break
                time.sleep(0.05)
            self.stop()
        finally:
            if in_main:
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
        codes = {name: n.process.returncode for name, n in self.nodes.items()}
        required = self.required()
        return LaunchResult(codes, required.process.returncode if required else None,
                            self._interrupted or stop.requested(), time.monotonic() - start,
                            list(self.lines))

    def _on_signal(self, signum, frame) -> None:  # noqa: ARG002
        self._interrupted = True

    def stop(self, grace_s: float = 15.0) -> None:
        """SIGINT each group of STOP_ORDER and wait for it, then the others; escalate if
        they linger."""
        groups = [[n for n in self.nodes.values()
                   if set(executables_of(n.launch)) & set(executables)]
                  for executables in STOP_ORDER]
        grouped = {id(n) for group in groups for n in group}
        groups.append([n for n in self.nodes.values() if id(n) not in grouped])
        for group in groups:
            alive = [n for n in group if n.process.poll() is None]
            for n in alive:
                _signal_group(n.process, signal.SIGINT)
            for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0), (None, 5.0)):
                deadline = time.monotonic() + wait_s
                while time.monotonic() < deadline and any(n.process.poll() is None for n in alive):
                    time.sleep(0.02)
                alive = [n for n in alive if n.process.poll() is None]
                if not alive or sig is None:
                    break
                if sig == signal.SIGTERM:
                    self._ask_for_stacks(alive, grace_s)
                for n in alive:
                    self._emit(f'[launch] {n.name} did not stop, sending {sig.name}')
                    _signal_group(n.process, sig)
        for n in self.nodes.values():
            n.pump.join(timeout=5.0)
        for n in self.nodes.values():
            if n.process.returncode == -stop.TEARDOWN_HUNG_SIGNAL:
                self._emit(f'[launch] warning: {n.name} did its work, then hung in its DDS '
                           'teardown and ended itself (its stacks are above); its peers '
                           'dropped it after its lease')
        with self._lock:
            if self.log is not None:
                self.log.close()
                self.log = None


    def _ask_for_stacks(self, nodes, grace_s: float) -> None:
        """The package's nodes that ignored SIGINT print their threads' stacks into their
        log (stop.STACK_SIGNAL), so that launch.log says where each hung."""
        ours = [n for n in nodes if self.programs is not None
                and n.launch.executable in self.programs]
        for n in ours:
            self._emit(f'[launch] {n.name} did not stop within {grace_s:g} s of SIGINT; '
                       'its Python stacks follow')
            try:
                os.kill(n.process.pid, stop.STACK_SIGNAL)
            except ProcessLookupError:
                pass
        if ours:
            time.sleep(1.0)     # for the stacks to reach the log before the next signal


def _signal_group(process: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        pass
