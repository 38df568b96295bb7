"""What every fmfc_ros node shares: parameters, QoS, latched outputs, logging, spinning.

- Parameters: a node declares exactly the parameters of its node type
  (``fmfc_ros.graph.node_types``: the spec of each, with its type, range, unit and description,
  and its default from the package's own parameter files); ``--ros-args`` and params
  files override them as usual. The node builds its core objects from the declared values
  with the same builders as the in-process engine, which validate them; a bad value stops
  the node with one line naming the node, the parameter and the accepted range (exit 2).
  At run time, changes go through the same checks and are refused with the reason.
- QoS: every subscription is reliable and volatile, keep-last ``qos.depth`` (odometry may
  be best effort, ``qos.odometry_reliability``), so any publisher matches it, default QoS
  included. Publishers offer transient-local and are *latched*: when a subscriber
  matches, the last sample (``LatchedPublisher``) goes out again, so a reader that
  matched late, or a node restarted mid-run, has the current value at once without
  asking for transient-local. Readers ignore such repeats (same stamp, same content).
- Topic names from ``topics.*`` (config/topics.yaml), relative to the namespace.
- Lockstep: a node takes part in the start handshake on ``lockstep/ready``
  (``fmfc_ros.runtime.handshake``): its inputs discovered, its writers matched to every reader.
- Stops: SIGINT and SIGTERM end the spin loop where it stands (``fmfc_ros.runtime.stop``); the
  node shuts down in order and exits 0.
- ``run_node`` is every executable's ``main``.
"""
from __future__ import annotations

import os
import sys
import time
from collections import Counter
from typing import Any, Callable, Iterable, Mapping

import rclpy
import rclpy.clock
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from fmfc_ros.runtime import shm_ports, stop
from fmfc_ros.runtime.dds_profile import with_package_profile
from fmfc_ros.runtime.handshake import Report, output_report, waiting_for
from fmfc_ros.loops.events import LoopEvent
from fmfc_ros.graph.node_types import NodeType, inferred_spec, node_type
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec

_KIND_TYPE = {
    'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
    'bool': ParameterType.PARAMETER_BOOL, 'str': ParameterType.PARAMETER_STRING,
    'float[]': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'int[]': ParameterType.PARAMETER_INTEGER_ARRAY,
    'str[]': ParameterType.PARAMETER_STRING_ARRAY,
}
_KIND_PARAMETER_TYPE = {
    'float': Parameter.Type.DOUBLE, 'int': Parameter.Type.INTEGER, 'bool': Parameter.Type.BOOL,
    'str': Parameter.Type.STRING, 'float[]': Parameter.Type.DOUBLE_ARRAY,
    'int[]': Parameter.Type.INTEGER_ARRAY, 'str[]': Parameter.Type.STRING_ARRAY,
}


def descriptor(name: str, spec: Spec, read_only: bool) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, type=_KIND_TYPE[spec.kind], read_only=read_only,
                            description=f'{spec.description}; accepted: {spec.accepted()}')
    if spec.kind == 'float' and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'int' and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
    if spec.choices:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    return d


def _plain(value: Any) -> Any:
    if hasattr(value, 'tolist'):
        return value.tolist()
    return list(value) if isinstance(value, tuple) else value


def log_at(logger, level: str, message: str) -> None:
    """Log ``message`` at ``level`` (rclpy refuses one call site logging at two levels)."""
    if level == 'error':
        logger.error(message)
    elif level == 'warning':
        logger.warning(message)
    else:
        logger.info(message)


class RateLimitedLog:
    """Log a repeated message at most once per ``period_s`` (wall time), counting the rest."""

    def __init__(self, logger, period_s: float = 2.0) -> None:
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def __call__(self, key: str, message: str, level: str = 'warning') -> None:
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self._period:
            self._last[key] = now
            suffix = f' ({self.counts[key]} so far)' if self.counts[key] > 1 else ''
            log_at(self._logger, level, message + suffix)


class LatchedPublisher:
    """A publisher that sends its last sample again whenever a subscriber matches.

    ``publish`` takes a message or its CDR bytes. ``snapshot``, if given, returns what a
    new subscriber needs instead of the last sample (the trajectory generator's whole
    window ahead of the clock)."""

    def __init__(self, node: Node, msg_type, topic: str, qos: QoSProfile,
                 snapshot: Callable[[], Any] | None = None) -> None:
        self._last: Any = None
        self._snapshot = snapshot
        self.count = 0
        self.publisher = node.create_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(matched=self._matched))

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    @property
    def last(self) -> Any:
        """The last sample published (None before the first)."""
        return self._last

    def publish(self, msg) -> None:
        self.publisher.publish(msg)
        self._last = msg
        self.count += 1

    def _matched(self, info) -> None:
        if info.current_count_change <= 0:
            return
        again = self._snapshot() if self._snapshot is not None else self._last
        if again is not None:
            self.publisher.publish(again)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def wait_for_all_acked(self, timeout) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


class FmfcNode(Node):
    """Base of the package's nodes (see the module docstring)."""

    executable = ''

    def __init__(self, default_name: str | None = None) -> None:
        super().__init__(default_name or self.executable)
        self._latched: list[LatchedPublisher] = []
        self.node_type: NodeType = node_type(self.executable)
        self._specs = self.node_type.specs()
        self.where = f'node {self.get_fully_qualified_name()}'
        self._declare(self.node_type.defaults(self.get_namespace()))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self.rejections = RateLimitedLog(self.get_logger())

    # -- parameters ------------------------------------------------------------------
    def _declare(self, defaults: Mapping[str, Any]) -> None:
        overrides = getattr(self, '_parameter_overrides', {})
        dynamic = self.node_type.dynamic_parameters()
        blocks = {n: p.value for n, p in overrides.items()
                  if self.node_type.in_block(n) and n not in defaults}
        for name, value in {**defaults, **blocks}.items():
            spec = self._specs.get(name) or inferred_spec(name, value)
            self._coerce_override(overrides, name, spec)
            read_only = name not in dynamic
            try:
                if isinstance(value, list) and not value:
                    self.declare_parameter(name, _KIND_PARAMETER_TYPE[spec.kind],
                                           descriptor(name, spec, read_only))
                else:
                    self.declare_parameter(name, value, descriptor(name, spec, read_only))
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                given = overrides[name].value if name in overrides else value
                raise ParameterError(f'parameter {name!r} = {given!r} refused ({exc}); '
                                     f'accepted: {spec.accepted()}') from exc
        unknown = sorted(set(overrides) - set(defaults) - set(blocks) - {'use_sim_time'})
        if unknown:
            self.get_logger().warning(
                'ignoring parameter(s) this node does not have: ' + ', '.join(unknown))

    @staticmethod
    def _coerce_override(overrides: dict, name: str, spec: Spec) -> None:
        """Accept integers where a float (array) is declared, as YAML users expect."""
        p = overrides.get(name)
        if p is None:
            return
        if spec.kind == 'float' and p.type_ == Parameter.Type.INTEGER:
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(p.value))
        elif spec.kind == 'float[]' and p.type_ == Parameter.Type.INTEGER_ARRAY:
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                        [float(v) for v in p.value])

    def parameter_values(self) -> dict[str, Any]:
        """Every declared parameter as plain Python values (arrays as lists)."""
        out = {}
        for name, param in self._parameters.items():
            value = _plain(param.value)
            spec = self._specs.get(name)
            if value is None and spec is not None and spec.kind.endswith('[]'):
                value = []  # declared by type with an empty default
            out[name] = value
        return out

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {}
        for p in params:
            spec = self._specs.get(p.name)
            value = _plain(p.value)
            if spec is not None:
                try:
                    spec.check(value, self.where, p.name)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            changes[p.name] = value
        reason = self.validate_changes(changes)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        self.apply_changes({p.name: _plain(p.value) for p in params})

    def validate_changes(self, changes: dict[str, Any]) -> str | None:
        """Reason to refuse run-time ``changes``, or None to accept them."""
        return None

    def apply_changes(self, changes: dict[str, Any]) -> None:
        """Act on accepted run-time changes."""

    # -- topics and QoS ------------------------------------------------------------------
    def topic(self, key: str) -> str:
        return self.get_parameter(f'topics.{key}').value

    def output_qos(self, depth_scale: int = 1) -> QoSProfile:
        return QoSProfile(depth=self.get_parameter('qos.depth').value * depth_scale,
                          reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def input_qos(self, depth: int | None = None) -> QoSProfile:
        """Reliable, volatile: matches any publisher that offers reliable delivery."""
        return QoSProfile(depth=depth or self.get_parameter('qos.depth').value,
                          reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=DurabilityPolicy.VOLATILE)

    def clock_qos(self) -> QoSProfile:
        """/clock as rclpy's own time source takes it (best effort, volatile): any clock
        publisher matches; a lost tick is made up by the next."""
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                          history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

    def odometry_qos(self, depth: int | None = None) -> QoSProfile:
        """``qos.odometry_reliability``: best effort also matches sensor-data publishers."""
        qos = self.input_qos(depth)
        if self.get_parameter('qos.odometry_reliability').value == 'best_effort':
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        return qos

    def latched_publisher(self, msg_type, key_or_topic: str, depth_scale: int = 1,
                          snapshot: Callable[[], Any] | None = None) -> LatchedPublisher:
        topic = key_or_topic if key_or_topic.startswith('/') else self.topic(key_or_topic)
        publisher = LatchedPublisher(self, msg_type, topic, self.output_qos(depth_scale), snapshot)
        self._latched.append(publisher)
        return publisher

    def stamp_too_far_ahead(self, stamp_ns: int) -> str | None:
        """Why an input stamped ``stamp_ns`` is refused as from the future, or None
        (``loop.max_stamp_lead_s``; not checked before the clock has started)."""
        if not hasattr(self, '_stamp_lead_ns'):   # read-only: read once, not per message
            self._stamp_lead_ns = int(self.get_parameter('loop.max_stamp_lead_s').value * 1e9)
        now = self.get_clock().now().nanoseconds
        if now > 0 and stamp_ns > now + self._stamp_lead_ns:
            return (f'stamp {stamp_ns / 1e9:.3f} s is more than {self._stamp_lead_ns / 1e9:g} s '
                    f'ahead of the clock ({now / 1e9:.3f} s; loop.max_stamp_lead_s)')
        return None

    # -- logging -------------------------------------------------------------------------
    def log_events(self, events: Iterable[LoopEvent]) -> None:
        """What a loop core had to say: repeated kinds rate-limited, the rest as they come."""
        for event in events:
            if event.key is None:
                log_at(self.get_logger(), event.level, event.message)
            else:
                self.rejections(event.key, event.message, event.level)

    # -- life cycle ----------------------------------------------------------------------
    def shutdown(self) -> None:
        """Hook for nodes to flush files before they are destroyed."""

    def start_handshake(self, topics: Iterable[str],
                        also: Callable[[], bool] | None = None, also_name: str = '') -> None:
        """Take part in the lockstep start handshake (``fmfc_ros.runtime.handshake``): report on
        ``lockstep/ready``, whenever the report changes until the run has started, whether
        a publisher of every topic in ``topics`` has been discovered (and ``also()``
        holds; ``also_name`` says what it checks), this node's readers, and whether its
        writers have matched every reader they can see. The report is latched: a simulator
        that subscribes later gets it."""
        topics = [self.resolve_topic_name(t) for t in topics]
        self._ready_publisher = self.latched_publisher(String, 'lockstep_ready')
        last: list[str] = []

        def check() -> None:
            if self.get_parameter('use_sim_time').value and self.get_clock().now().nanoseconds > 0:
                timer.cancel()   # the run has started
                return
            unseen = [t for t in topics if self.count_publishers(t) == 0]
            own_check = None if also is None or also() else (also_name or 'its own start check')
            text = self.handshake_report(not unseen and own_check is None,
                                         waiting_for(unseen, own_check)).to_json()
            if not last or text != last[0]:
                last[:] = [text]
                self._ready_publisher.publish(String(data=text))
        timer = self.create_timer(0.02, check, clock=rclpy.clock.Clock(
            clock_type=rclpy.clock.ClockType.STEADY_TIME))

    def handshake_report(self, ready: bool, waiting: tuple[str, ...] = ()) -> Report:
        """This node's part of the start handshake (see ``fmfc_ros.runtime.handshake``)."""
        ready_topic = self.resolve_topic_name(self.topic('lockstep_ready'))
        inputs = Counter(s.topic_name for s in self.subscriptions if s.topic_name != ready_topic)
        outputs = {}
        for publisher in self._latched:
            topic = publisher.topic_name
            if topic == ready_topic:
                continue
            readers = Counter(
                f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                for info in self.get_subscriptions_info_by_topic(topic))
            outputs[topic] = output_report(publisher.get_subscription_count(), readers)
        return Report(self.get_fully_qualified_name(), ready, dict(inputs), outputs, waiting)


EXECUTORS = ('events', 'single')


def make_executor():
    """The executor every node spins, chosen by ``FMFC_EXECUTOR``.

    ``events`` (default): rclpy's EventsExecutor, which halves the lockstep round trip
    here (docs/graph.md); it is driven by ``spin_once`` only, since its ``spin()`` busy-
    loops without delivering messages across processes in this build (ENVIRONMENT.md).
    ``single``: the SingleThreadedExecutor. MultiThreadedExecutor is far too slow here.
    """
    import os
    kind = os.environ.get('FMFC_EXECUTOR', 'events')
    if kind not in EXECUTORS:
        raise ParameterError(f'FMFC_EXECUTOR={kind!r}; accepted: {", ".join(EXECUTORS)}')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def spin_until_stopped(node: FmfcNode) -> None:
    executor = make_executor()
    executor.add_node(node)
    try:
        while not stop.requested() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.remove_node(node)


class NodeFailure(RuntimeError):
    """A run-time failure that ends the node with exit code 1 and one clear line."""


def run_node(factory: Callable[[], FmfcNode], args: list[str] | None = None,
             spin: Callable[[FmfcNode], None] | None = None) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM or the end of its work, shut
    down in order. Configuration errors exit 2, run-time failures 1, a stop 0."""
    name = getattr(factory, 'executable', '') or 'node'
    stop.install()
    node = None
    code = 0
    try:
        with stop.raising():
            check_params_files(sys.argv if args is None else args)
            shm_ports.heal(name)
            with_package_profile(os.environ)   # a node started on its own, as launched
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            # Built whole, stops deferred: a stop that lands between the end of the
            # constructor and this assignment would leave a node (and the bag a recorder
            # has begun) that nothing shuts down. The stop raises right after.
            with stop.deferred():
                node = factory()
        (spin or spin_until_stopped)(node)
    except (ParameterError, _rclpy.RCLError) as exc:
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        code = 2
    except NodeFailure as exc:
        print(f'[{node.get_name() if node else name}] error: {exc}', file=sys.stderr, flush=True)
        code = 1
    except stop.StopRequested:
        pass
    finally:
        # Outside stop.raising(): a second signal now only sets the flag, so the node's
        # files are written in full.
        if node is not None:
            node.shutdown()
        teardown = [node.destroy_node] if node is not None else []
        finish_within(TEARDOWN_TIMEOUT_S, teardown + [rclpy.try_shutdown], work_done=code == 0)
    return code


#: Wall time the DDS teardown (destroy_node, rclpy shutdown) may take once the node's
#: files are written. In 2 of 14 fresh-clone suite runs here (2026-12-22) a forked node
#: hung inside rclpy's Node.destroy_node (``destroy_when_not_in_use``, the rcl node
#: itself, after its publishers and subscriptions were gone) past SIGINT and SIGTERM; it
#: did not happen in 137 launches stopped at the end of their flight and 100 SIGINTed in
#: the middle of it (with a gdb watch on every teardown over 2 s), so its cause is not
#: known.
TEARDOWN_TIMEOUT_S = 5.0
#: Between the stack dump and the end of a process whose teardown hung.
TEARDOWN_END_AFTER_DUMP_S = 0.5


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
    import faulthandler
    import signal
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
