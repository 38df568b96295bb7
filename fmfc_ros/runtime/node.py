"""The base of the package's nodes: what every node is to ROS, so that a node module only
declares its node type, converts messages, calls its loop core and publishes.

- Parameters: exactly those of the node type (``runtime.parameters``), checked once on
  each path by the core.
- Topics from ``topics.*`` (``graph.topics``), relative to the namespace; QoS from
  ``runtime.qos`` (every input matches a default-QoS peer).
- Outputs are latched (``runtime.publishers``).
- Lockstep: ``start_handshake`` makes the node a participant (``runtime.lockstep``).
- Life: ``runtime.process.run_node`` builds, spins and tears it down; ``shutdown`` is the
  hook to flush files first. In a container (``runtime.container``) several nodes share
  one process: each is built within ``built_with`` its own arguments.
"""
from __future__ import annotations

import contextlib
import threading
from typing import Any, Callable, Iterable, Iterator

from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.time import Time
from rclpy.qos import QoSProfile

from fmfc_ros.graph.node_types import NodeType, node_type
from fmfc_ros.graph.topics import QosSettings, topic_names
from fmfc_ros.loops.events import LoopEvent
from fmfc_ros.model.control_period import StampLead
from fmfc_ros.runtime import qos
from fmfc_ros.runtime.lockstep import LockstepParticipant
from fmfc_ros.runtime.log import RateLimitedLog, log_at
from fmfc_ros.runtime.parameters import NodeParameters
from fmfc_ros.runtime.publishers import LatchedPublisher


#: The rclpy ``Node`` options of the nodes being built in this thread (``built_with``).
_building = threading.local()


@contextlib.contextmanager
def built_with(**options: Any) -> Iterator[None]:
    """The package's nodes built within this block get these rclpy ``Node`` options
    (``cli_args``, ``use_global_arguments``): how a container gives each of its nodes its
    own name, namespace, params files and remaps in one context, as a ROS 2 component
    container does; a node's constructor takes no arguments of its own."""
    previous = getattr(_building, 'options', {})
    _building.options = options
    try:
        yield
    finally:
        _building.options = previous


class FmfcNode(Node):
    """Base of the package's nodes (see the module docstring)."""

    executable = ''

    def __init__(self, default_name: str | None = None) -> None:
        super().__init__(default_name or self.executable, **getattr(_building, 'options', {}))
        self.latched: list[LatchedPublisher] = []
        self.node_type: NodeType = node_type(self.executable)
        self.where = f'node {self.get_fully_qualified_name()}'
        self.parameters = NodeParameters(self, self.node_type, self.validate_changes,
                                         self.apply_changes)
        values = self.parameters.values()
        self._topics = topic_names(values, self.where)
        self._qos = QosSettings.from_params(values, self.where,
                                            odometry='qos.odometry_reliability' in values)
        self._stamp_lead = StampLead.from_params(values, self.where) \
            if 'loop.max_stamp_lead_s' in values else None
        self.rejections = RateLimitedLog(self.get_logger())
        self.participant: LockstepParticipant | None = None
        self._owns_clock = False

    # -- parameters ------------------------------------------------------------------
    def parameter_values(self) -> dict[str, Any]:
        """Every declared parameter as plain Python values (arrays as lists)."""
        return self.parameters.values()

    def validate_changes(self, changes: dict[str, Any]) -> str | None:
        """Reason to refuse run-time ``changes``, or None to accept them. Nodes that
        rebuild their core from the new values let it check them; by default each
        changed parameter is checked by its Spec."""
        return self.parameters.check_by_spec(changes, self.where)

    def apply_changes(self, changes: dict[str, Any]) -> None:
        """Act on accepted run-time changes."""

    # -- topics and QoS ------------------------------------------------------------------
    def topic(self, key: str) -> str:
        return self._topics[key]

    def output_qos(self, depth_scale: int = 1) -> QoSProfile:
        return qos.output_qos(self._qos, depth_scale)

    def input_qos(self, depth: int | None = None) -> QoSProfile:
        return qos.input_qos(self._qos, depth)

    def clock_qos(self) -> QoSProfile:
        return qos.clock_qos()

    def odometry_qos(self, depth: int | None = None) -> QoSProfile:
        return qos.odometry_qos(self._qos, depth)

    def latched_publisher(self, msg_type, key_or_topic: str, depth_scale: int = 1,
                          snapshot: Callable[[], Any] | None = None) -> LatchedPublisher:
        topic = key_or_topic if key_or_topic.startswith('/') else self.topic(key_or_topic)
        publisher = LatchedPublisher(self, msg_type, topic, self.output_qos(depth_scale), snapshot)
        self.latched.append(publisher)
        return publisher

    def stamp_too_far_ahead(self, stamp_ns: int) -> str | None:
        """Why an input stamped ``stamp_ns`` is refused as from the future, or None
        (``loop.max_stamp_lead_s``; not checked before the clock has started)."""
        return self._stamp_lead.refusal(stamp_ns, self.get_clock().now().nanoseconds)

    # -- sim time ------------------------------------------------------------------------
    def own_the_clock(self) -> None:
        """This node subscribes /clock itself (raw, for its loop): with ``use_sim_time``,
        its ROS clock is set from those ticks (``take_sim_time``) and rclpy's time source
        does not subscribe /clock a second time, which had every tick delivered to the
        node twice (a lockstep step's DDS deliveries: 3 of them, one per such node, were
        these copies). Without ``use_sim_time`` nothing changes."""
        source = self._time_source
        if not self.get_parameter('use_sim_time').value:
            return
        if source._clock_sub is not None:
            self.destroy_subscription(source._clock_sub)
            source._clock_sub = None
        # rclpy would subscribe again when use_sim_time is set at run time.
        source._subscribe_to_clock_topic = lambda: None
        self._owns_clock = True

    def take_sim_time(self, now_ns: int) -> None:
        """A /clock tick this node took: its ROS clock reads ``now_ns`` from here on (as
        rclpy's time source would have set it from its own copy)."""
        if not self._owns_clock:
            return
        source = self._time_source
        now = Time(nanoseconds=now_ns, clock_type=ClockType.ROS_TIME)
        source._last_time_set = now
        for clock in source._associated_clocks:
            clock.set_ros_time_override(now)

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
        """Take part in the lockstep start handshake (``runtime.lockstep``)."""
        self.participant = LockstepParticipant(self, topics, also, also_name)
