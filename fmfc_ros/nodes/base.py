"""What every fmfc_ros node shares.

- Parameters: each node declares every parameter its graph entry gives it
  (``config/graph.yaml``, so a node started alone has the package defaults), with a
  descriptor (type, description with unit and accepted range, read-only flag) taken
  from the core's ``Spec`` where one exists. ``--ros-args`` overrides apply as usual. The
  node then builds its core objects from the declared values with the same builders as
  the in-process engine, which validate them; a bad value stops the node with one line
  naming the node, the parameter and the accepted range (exit code 2). At run time,
  changes go through the same checks and are refused with the reason.
- QoS: reliable, keep-last ``qos.depth``; outputs offer transient-local durability,
  inputs request ``qos.input_durability``.
- Topic names from ``topics.*`` (config/topics.yaml), relative to the namespace.
- Lockstep: a node announces its name on ``lockstep/ready`` once its endpoints exist.
- ``run_node`` is every executable's ``main``.
"""
from __future__ import annotations

import sys
import time
from typing import Any, Callable, Iterable, Mapping

import rclpy
import rclpy.clock
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from fmfc_ros.graph import load_graph
from fmfc_ros.paramfile import ParameterError
from fmfc_ros.spec import Spec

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

COMMON_SPECS = (
    Spec('qos.depth', 'int', 'history depth of every publisher and subscription', '',
         low=1, high=100_000),
    Spec('qos.input_durability', 'str', 'durability the node\'s inputs request',
         choices=('transient_local', 'volatile')),
)

TOPIC_DESCRIPTIONS = {
    'odometry': 'noisy odometry (nav_msgs/Odometry)',
    'ground_truth': 'exact odometry (nav_msgs/Odometry)',
    'wind_speed': 'air velocity, world frame (geometry_msgs/Vector3Stamped)',
    'motor_speed': 'rotor speed command (sensor_msgs/JointState)',
    'trajectory': 'reference trajectory (trajectory_msgs/MultiDOFJointTrajectory)',
    'pose': 'set point (geometry_msgs/PoseStamped)',
    'attitude_thrust': 'roll, pitch, yaw, thrust command (sensor_msgs/JointState)',
    'controller_state': 'position controller internals (sensor_msgs/JointState)',
    'attitude_state': 'attitude controller internals (sensor_msgs/JointState)',
    'metrics': 'online ISE / ISCI (diagnostic_msgs/DiagnosticArray)',
    'lockstep_ready': 'lockstep start handshake (std_msgs/String)',
}
TOPIC_SPECS = tuple(Spec(f'topics.{key}', 'str', f'topic name of the {text}, relative to the '
                         'namespace') for key, text in TOPIC_DESCRIPTIONS.items())


def spec_table(*groups: Iterable[Spec], prefix: str = '') -> dict[str, Spec]:
    """Specs by full parameter name."""
    table: dict[str, Spec] = {}
    for group in groups:
        for spec in group:
            table[prefix + spec.name] = spec
    return table


def inferred_spec(name: str, value: Any) -> Spec:
    """A spec for a parameter the core validates as part of a larger block."""
    if isinstance(value, bool):
        kind = 'bool'
    elif isinstance(value, int):
        kind = 'int'
    elif isinstance(value, float):
        kind = 'float'
    elif isinstance(value, str):
        kind = 'str'
    elif isinstance(value, (list, tuple)) and value:
        if all(isinstance(v, str) for v in value):
            kind = 'str[]'
        elif all(isinstance(v, bool) for v in value):
            raise ParameterError(f'parameter {name!r}: boolean lists are not supported')
        elif all(isinstance(v, int) for v in value):
            kind = 'int[]'
        else:
            kind = 'float[]'
    else:
        raise ParameterError(f'parameter {name!r} = {value!r}: cannot tell its type')
    return Spec(name, kind, 'checked with its block by the core (see config/)')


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


def default_parameters(executable: str) -> dict[str, Any]:
    """The parameters the package's graph gives ``executable`` (its defaults)."""
    return load_graph().node_by_executable(executable).parameters()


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
            getattr(self._logger, level)(message + suffix)


class FmfcNode(Node):
    """Base of the package's nodes (see the module docstring)."""

    executable = ''
    #: Parameters that may change at run time (all others are read-only).
    dynamic_parameters: frozenset[str] = frozenset()

    def __init__(self, default_name: str, specs: Mapping[str, Spec]) -> None:
        super().__init__(default_name)
        self._specs = {**spec_table(COMMON_SPECS, TOPIC_SPECS), **specs}
        self._declare(default_parameters(self.executable))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self.rejections = RateLimitedLog(self.get_logger())

    # -- parameters ------------------------------------------------------------------
    def _declare(self, defaults: Mapping[str, Any]) -> None:
        overrides = getattr(self, '_parameter_overrides', {})
        for name, value in defaults.items():
            if name == 'use_sim_time':
                continue  # rclpy declares it
            spec = self._specs.get(name) or inferred_spec(name, value)
            self._coerce_override(overrides, name, spec)
            read_only = name not in self.dynamic_parameters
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
        unknown = sorted(set(overrides) - set(defaults) - {'use_sim_time'})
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
            value = param.value
            if hasattr(value, 'tolist'):
                value = value.tolist()
            elif isinstance(value, tuple):
                value = list(value)
            spec = self._specs.get(name)
            if value is None and spec is not None and spec.kind.endswith('[]'):
                value = []  # declared by type with an empty default
            out[name] = value
        return out

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {}
        for p in params:
            spec = self._specs.get(p.name)
            value = p.value.tolist() if hasattr(p.value, 'tolist') else p.value
            if spec is not None:
                try:
                    spec.check(value, f'node {self.get_fully_qualified_name()}', p.name)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            changes[p.name] = list(value) if isinstance(value, tuple) else value
        reason = self.validate_changes(changes)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        changes = {p.name: (p.value.tolist() if hasattr(p.value, 'tolist') else p.value)
                   for p in params}
        self.apply_changes(changes)

    def validate_changes(self, changes: dict[str, Any]) -> str | None:
        """Reason to refuse run-time ``changes``, or None to accept them."""
        return None

    def apply_changes(self, changes: dict[str, Any]) -> None:
        """Act on accepted run-time changes."""

    # -- topics and QoS ------------------------------------------------------------------
    def topic(self, key: str) -> str:
        return self.get_parameter(f'topics.{key}').value

    def output_qos(self) -> QoSProfile:
        return QoSProfile(depth=self.get_parameter('qos.depth').value,
                          reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def subscribe_control_odometry(self, callback: Callable[[Any], None], period_ns: int):
        """Subscribe ``topics.odometry`` for control: only the samples at control instants
        (multiples of ``period_ns``) are deserialised and passed on. A faster sensor
        (``odometry_rate_multiplier``) would otherwise cost a full deserialisation per
        sample that is then dropped (a third of a core per controller at 1 kHz here)."""
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message

        from fmfc_ros.wire import MessageError, cdr_header_stamp_ns

        def on_cdr(data: bytes) -> None:
            try:
                stamp_ns = cdr_header_stamp_ns(data)
            except MessageError as exc:
                self.rejections('odometry-shape', f'odometry refused: {exc}')
                return
            if stamp_ns % period_ns:
                return
            try:
                msg = deserialize_message(data, Odometry)
            except Exception as exc:   # rclpy raises its own RCLError/RuntimeError types
                self.rejections('odometry-shape', f'odometry refused: not a valid '
                                f'nav_msgs/Odometry ({exc})')
                return
            callback(msg)
        return self.create_subscription(Odometry, self.topic('odometry'), on_cdr,
                                        self.input_qos(), raw=True)

    def input_qos(self, durability: str | None = None) -> QoSProfile:
        durability = durability or self.get_parameter('qos.input_durability').value
        return QoSProfile(depth=self.get_parameter('qos.depth').value,
                          reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=(DurabilityPolicy.TRANSIENT_LOCAL
                                      if durability == 'transient_local'
                                      else DurabilityPolicy.VOLATILE))

    def stamp_too_far_ahead(self, stamp_ns: int) -> str | None:
        """Why an input stamped ``stamp_ns`` is refused as from the future, or None
        (``loop.max_stamp_lead_s``; not checked before the clock has started)."""
        if not hasattr(self, '_stamp_lead_s'):   # read-only: read once, not per message
            self._stamp_lead_s = self.get_parameter('loop.max_stamp_lead_s').value
        lead_s = self._stamp_lead_s
        now = self.get_clock().now().nanoseconds
        if now > 0 and stamp_ns > now + lead_s * 1e9:
            return (f'stamp {stamp_ns / 1e9:.3f} s is more than {lead_s:g} s ahead of the clock '
                    f'({now / 1e9:.3f} s; loop.max_stamp_lead_s)')
        return None

    def shutdown(self) -> None:
        """Hook for nodes to flush files before they are destroyed."""

    def announce_ready_when_inputs_seen(self, topics: Iterable[str],
                                        also: Callable[[], bool] | None = None) -> None:
        """Tell a lockstep simulator this node is ready once a publisher of every topic in
        ``topics`` has been discovered (its own endpoints exist by then), and ``also()``
        holds if given."""
        topics = [self.resolve_topic_name(t) for t in topics]
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._ready_publisher = self.create_publisher(String, self.topic('lockstep_ready'), qos)

        def check() -> None:
            if all(self.count_publishers(t) > 0 for t in topics) and (also is None or also()):
                self._ready_publisher.publish(String(data=self.get_fully_qualified_name()))
                timer.cancel()
        timer = self.create_timer(0.02, check, clock=rclpy.clock.Clock(
            clock_type=rclpy.clock.ClockType.STEADY_TIME))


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


def spin_forever(node: FmfcNode) -> None:
    executor = make_executor()
    executor.add_node(node)
    while rclpy.ok():
        executor.spin_once(timeout_sec=0.1)


def run_node(factory: Callable[[], FmfcNode], args: list[str] | None = None,
             spin: Callable[[FmfcNode], None] | None = None,
             drain_on_signal: bool = False) -> int:
    """Init rclpy, build the node, spin until shutdown; configuration errors exit 2.

    With ``drain_on_signal``, SIGINT and SIGTERM stop the node only after the messages
    already in flight have been processed (see ``spin_and_drain``), so a recorder loses
    nothing that was sent before it was told to stop.
    """
    name = getattr(factory, 'executable', '') or 'node'
    try:
        check_params_files(sys.argv if args is None else args)
        if drain_on_signal:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        else:
            rclpy.init(args=args)
    except (ParameterError, _rclpy.RCLError) as exc:
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        return 2
    node = None
    code = 0
    try:
        try:
            node = factory()
        except ParameterError as exc:
            print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
            return 2
        if drain_on_signal:
            spin_and_drain(node)
        else:
            (spin or spin_forever)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except NodeFailure as exc:
        print(f'[{node.get_name() if node else "node"}] error: {exc}', file=sys.stderr, flush=True)
        code = 1
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def check_params_files(argv: Iterable[str]) -> None:
    """Refuse ``--params-file`` files that are missing, empty or malformed before rcl reads
    them (rcl takes an empty file or a bare string silently, and a parse error comes out as
    a traceback)."""
    from fmfc_ros.paramfile import load_param_file
    argv = list(argv)
    for flag, path in zip(argv, argv[1:]):
        if flag == '--params-file':
            load_param_file(path)


def spin_and_drain(node: FmfcNode, quiet_s: float = 0.3, limit_s: float = 10.0) -> None:
    """Spin until SIGINT/SIGTERM, then until no message has arrived for ``quiet_s``."""
    import signal

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    executor = make_executor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    activity = getattr(node, 'activity', lambda: 0)
    deadline = time.monotonic() + limit_s
    last, quiet_since = activity(), time.monotonic()
    while time.monotonic() - quiet_since < quiet_s and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if activity() != last:
            last, quiet_since = activity(), time.monotonic()
    executor.remove_node(node)


class NodeFailure(RuntimeError):
    """A run-time failure that ends the node with exit code 1 and one clear line."""
