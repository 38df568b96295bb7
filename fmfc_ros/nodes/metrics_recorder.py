"""metrics_recorder: online ISE / ISCI, and the run's MCAP bag.

Metrics: ground truth (``ground_truth/odometry``), the reference in force
(``command/trajectory``, ``command/pose``) and the commanded thrust
(``command/attitude_thrust``) are paired by stamp by ``fmfc_ros.model.metrics.StampedMetrics``,
the class ``fmfc bag metrics`` uses offline. The running figures go out on ``metrics``
(diagnostic_msgs/DiagnosticArray, header stamp = the last sample included) every
``publish_period_s`` of sim time; a JSON summary is written at shutdown
(``summary_path``), with the messages received and recorded per topic.

Bag (``bag_path``): every topic of the graph by default (``record_include`` /
``record_exclude`` regular expressions on full topic names), discovered as publishers
appear and subscribed raw, so the bag holds the exact CDR bytes received, with the
publishers' QoS (``fmfc_ros.bag.writer``); a publisher that joins later with QoS the
topic's subscription cannot match gets a subscription of its own (copies that two
subscriptions both receive are recorded once), and every publisher is listed in the bag. The run's configuration (``run_config_path``,
written by ``fmfc launch``) and this node's parameters become MCAP metadata records.
The bag is flushed every ``bag_flush_interval_s`` of wall time; SIGINT or SIGTERM
finalise it after the messages in flight have been processed; after a SIGKILL what
was flushed is recoverable with ``fmfc bag recover``. A write error (disk full, ...)
stops the node with an error that says so, keeping what was already written.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.messages import cdr

from fmfc_ros.runtime import stop
from fmfc_ros.messages.types import message_class
from fmfc_ros.bag.recording import RecentMessages, RecorderSettings
from fmfc_ros.bag.writer import BagError, BagWriter, TopicInfo, qos_dict
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.metrics import StampedMetrics
from fmfc_ros.runtime.executor import make_executor
from fmfc_ros.runtime.node import FmfcNode
from fmfc_ros.runtime.process import NodeFailure, run_node
from fmfc_ros.runtime.qos import covering_qos, recording_qos, serves
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.samples import NS_PER_S, seconds
from fmfc_ros.messages.wire import MessageError, metrics_message, pose_reference

def offered_qos(info) -> dict:
    """A publisher's QoS (rclpy TopicEndpointInfo) in rosbag2's form."""
    q = info.qos_profile
    return qos_dict(q.history.name.lower(), q.depth, q.reliability.name.lower(),
                    q.durability.name.lower(), q.deadline.nanoseconds, q.lifespan.nanoseconds,
                    q.liveliness.name.lower(), q.liveliness_lease_duration.nanoseconds,
                    q.avoid_ros_namespace_conventions)


class MetricsRecorderNode(FmfcNode):
    executable = 'metrics_recorder'

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.settings = settings = RecorderSettings.from_params(params, self.where)
        self.period_ns = control_period_ns(params, self.where)
        #: Each vehicle's metrics, by its name ('' for the one vehicle of this namespace).
        self.vehicles = {name: StampedMetrics(seconds(self.period_ns), settings.reference_stream)
                         for name in (settings.vehicles or ('',))}
        self.stamped = next(iter(self.vehicles.values()))
        self.summary_path = settings.summary_path
        self.publish_every = max(1, int(round(settings.publish_period_s * NS_PER_S / self.period_ns)))
        self.received: dict[str, int] = {}
        #: Stamps taken per vehicle; ``metrics`` goes out when the slowest has taken
        #: another ``publish_every``.
        self._consumed = dict.fromkeys(self.vehicles, 0)
        self._published_at = 0
        self.recorded: dict[str, int] = {}
        self.refused = {'trajectory': 0, 'attitude_thrust': 0}
        #: How the drain after a stop ended (spin_and_drain); None without a stop.
        self.drain: dict | None = None
        self.bag = None
        try:
            if settings.bag_path:
                with stop.deferred():   # a bag is begun whole (header, metadata) or not at all
                    self.bag = self._open_bag()
            self._set_up()
        except BaseException:
            # Interrupted (a stop during start-up, a bad parameter): the bag is finished,
            # empty but readable, never left without its summary section.
            with stop.deferred():
                self._close_bag()
            raise

    def _set_up(self) -> None:
        """Subscriptions, timers and the start handshake, once the bag is open."""
        self._channels: dict[str, int] = {}
        self._subscribed: set[str] = set()
        #: Per topic, the QoS of each of its subscriptions; the publishers seen (by topic
        #: and endpoint GID: node name) and how many each topic had at the last look.
        self._subscription_qos: dict[str, list[QoSProfile]] = {}
        self._recent: dict[str, RecentMessages] = {}
        self._seen_publishers: dict[tuple, str] = {}
        self._covered: set[tuple] = set()
        self._unnamed: set[str] = set()
        self._publisher_counts: dict[str, int] = {}
        self._discoveries = 0
        self._message_types: dict[str, type] = {}
        # Each metrics input's handler takes the raw bytes: ground truth, the command and
        # the trajectory are decoded by fmfc_ros.messages.cdr (the fields used), a pose deserialised.
        handlers = {'ground_truth': self._on_truth_cdr, 'trajectory': self._on_trajectory_cdr,
                    'pose': self._on_pose_cdr, 'attitude_thrust': self._on_command_cdr}
        #: Topic -> (handler, the vehicle it belongs to).
        self._handlers = {self._vehicle_topic(vehicle, key): (handler, vehicle)
                          for vehicle in self.vehicles for key, handler in handlers.items()}
        self.publisher = self.latched_publisher(DiagnosticArray, 'metrics')
        # The metrics inputs are subscribed from the start, reliable and volatile, so any
        # reliable publisher (a user's set points included) is heard from its first
        # message; the start handshake makes sure the graph's own publishers have matched
        # them before t = 0. Every other recorded topic is subscribed when its publishers
        # are discovered, with their QoS (rosbag2's rule: transient-local when all offer it,
        # so what they sent before the match is recorded too).
        settings = self.settings
        depth = settings.record_depth
        for key, msg_type in (('ground_truth', Odometry), ('trajectory', MultiDOFJointTrajectory),
                              ('pose', PoseStamped), ('attitude_thrust', JointState)):
            for vehicle in self.vehicles:
                self._subscribe(self._vehicle_topic(vehicle, key), msg_type, self.input_qos(depth))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.bag is not None:
            self._discover()
            self._discovery_timer = self.create_timer(0.1, self._discover, clock=steady)
            self.create_timer(settings.bag_flush_interval_s, self._flush, clock=steady)
        self._metrics_inputs = ['ground_truth', 'attitude_thrust'] + (
            ['trajectory'] if settings.reference_stream else [])
        # Without a reference stream (no trajectory generator in the graph) there is no
        # trajectory publisher to wait for: the references come when a user sends them.
        self._wait_for = settings.wait_for()
        inputs = [self._vehicle_topic(v, k) for v in self.vehicles for k in self._metrics_inputs]
        if self.bag is not None:
            inputs += self._wait_topics()
        self.start_handshake(inputs, also=self._recording_ready,
                             also_name="the bag's channels and subscriptions")

    # -- configuration -----------------------------------------------------------------
    def _vehicle_topic(self, vehicle: str, key: str) -> str:
        """Topic ``key`` of ``vehicle`` (its full name): under ``/<vehicle>/`` in a fleet,
        this node's namespace for its one vehicle."""
        topic = self.topic(key)
        if vehicle and not topic.startswith('/'):
            return f'/{vehicle}/{topic}'
        return self.resolve_topic_name(topic)

    #: Of ``record_wait_for``, the topics this node publishes itself (the world's in a fleet).
    OWN_TOPICS = ('metrics',)

    def _wait_topics(self) -> list[str]:
        """The full names of the topics to wait for (``record_wait_for``): absolute names as
        they are, this node's own outputs, and every other key once per vehicle."""
        out = []
        for key in self._wait_for:
            if key.startswith('/'):
                out.append(key)
            elif key in self.OWN_TOPICS:
                out.append(self.resolve_topic_name(self.topic(key)))
            else:
                out += [self._vehicle_topic(v, key) for v in self.vehicles]
        return out

    def _open_bag(self) -> BagWriter:
        settings = self.settings
        config = {}
        config_path = settings.run_config_path
        if config_path:   # read first: a bad file refuses the start before a bag exists
            try:
                config = json.loads(Path(config_path).read_text())
            except (OSError, ValueError) as exc:
                raise ParameterError(f'parameter \'run_config_path\': cannot read {config_path}: '
                                     f'{exc}') from exc
        try:
            bag = BagWriter(settings.bag_path, overwrite=settings.bag_overwrite,
                            chunk_size_bytes=settings.bag_chunk_size_bytes,
                            compression=settings.bag_compression)
        except BagError as exc:
            raise ParameterError(str(exc)) from exc
        for name, values in config.items():
            bag.add_metadata(f'fmfc_ros/{name}', values)
        bag.add_metadata(f'fmfc_ros/parameters{self.get_fully_qualified_name()}',
                         self.parameter_values())
        self.get_logger().info(f'recording to {bag.path}')
        return bag

    def _wanted(self, topic: str) -> bool:
        return self.settings.recorded(topic)

    # -- subscriptions ---------------------------------------------------------------------
    def _subscribe(self, topic: str, msg_type, qos: QoSProfile) -> None:
        """The topic's first subscription (later ones: ``_cover``)."""
        if topic in self._subscribed:
            return
        self._subscribed.add(topic)
        self.received.setdefault(topic, 0)
        self._message_types[topic] = msg_type
        self._add_subscription(topic, qos)

    def _add_subscription(self, topic: str, qos: QoSProfile) -> None:
        index = len(self._subscription_qos.setdefault(topic, []))
        self._subscription_qos[topic].append(qos)
        if index:
            self._recent.setdefault(topic, RecentMessages())
        self.create_subscription(self._message_types[topic], topic,
                                 lambda data, t=topic, i=index: self._on_raw(t, data, i),
                                 qos, raw=True)

    def _discover(self) -> None:
        """New topics to record, and new publishers of every recorded topic: each is
        written down (``fmfc bag info`` lists them) and, if none of the topic's
        subscriptions can match it (a volatile or best-effort newcomer beside
        transient-local publishers), given a subscription that does (rosbag2 would miss
        it: its one subscription is incompatible)."""
        if self.bag is None:
            return
        self._discoveries += 1
        full = self._discoveries % self.FULL_CHECK_EVERY == 0
        for topic, types in self.get_topic_names_and_types():
            if not self._wanted(topic) or len(types) != 1:
                continue
            if (topic in self._channels and topic in self._subscribed and not full
                    and topic not in self._unnamed):
                # The publisher query costs ~1/8 of the node: only when their number moved.
                if self.count_publishers(topic) == self._publisher_counts.get(topic):
                    continue
            publishers = self.get_publishers_info_by_topic(topic)
            self._publisher_counts[topic] = len(publishers)
            self._unnamed.discard(topic)
            if not publishers:
                continue
            if topic not in self._channels:
                self._add_channel(topic, types[0], publishers)
            if topic not in self._subscribed:
                self._subscribe(topic, message_class(types[0]), recording_qos(publishers, self.settings.record_depth))
            for publisher in publishers:
                self._cover(topic, publisher)

    #: Every this many discoveries (0.1 s apart), every topic's publishers are read again,
    #: their number unchanged or not (one left as another came).
    FULL_CHECK_EVERY = 10

    def _cover(self, topic: str, publisher) -> None:
        """A publisher of a recorded topic seen for the first time: a subscription that
        matches it if none does, and its record in the bag once discovery has named its
        node (ROS's node names arrive apart from DDS's endpoints, so a new endpoint can show
        as ``_NODE_NAME_UNKNOWN_`` for a while: the topic is looked at again until named)."""
        key = (topic, tuple(publisher.endpoint_gid))
        if key not in self._covered:
            self._covered.add(key)
            offered = publisher.qos_profile
            if not any(serves(qos, offered) for qos in self._subscription_qos.get(topic, [])):
                self._add_subscription(topic, covering_qos(offered, self.settings.record_depth))
                self.get_logger().info(
                    f'{topic}: a publisher joined offering {offered.reliability.name.lower()} '
                    f'{offered.durability.name.lower()}, which no subscription matched: '
                    'recording it through one of its own')
        if key in self._seen_publishers:
            return
        if publisher.node_name.startswith('_NODE_NAME_UNKNOWN'):
            self._unnamed.add(topic)
            return
        node = f'{publisher.node_namespace.rstrip("/")}/{publisher.node_name}'
        self._seen_publishers[key] = node
        record = {'topic': topic, 'node': node, 'qos': offered_qos(publisher),
                  'first_seen_ns': self.get_clock().now().nanoseconds}
        self._bag_call(lambda: self.bag.add_metadata(
            f'fmfc_ros/publisher/{len(self._seen_publishers) - 1}', record))

    def _add_channel(self, topic: str, type_name: str, publishers) -> None:
        type_hash = str(getattr(publishers[0], 'topic_type_hash', '') or '')
        info = TopicInfo(topic, type_name, [offered_qos(p) for p in publishers],
                         type_hash if type_hash.startswith('RIHS') else '')
        self._channels[topic] = self._bag_call(lambda: self.bag.add_topic(info))
        self.recorded.setdefault(topic, 0)

    def _recording_ready(self) -> bool:
        """The metrics inputs are subscribed, and every topic to wait for has a channel in
        the bag and a subscription."""
        inputs = [self._vehicle_topic(v, k) for v in self.vehicles for k in self._metrics_inputs]
        if not all(n in self._subscribed for n in inputs):
            return False
        if self.bag is None:
            return True
        return all(n in self._channels and n in self._subscribed for n in self._wait_topics())

    # -- messages --------------------------------------------------------------------------
    def _on_raw(self, topic: str, data: bytes, subscription: int = 0) -> None:
        recent = self._recent.get(topic)
        if recent is not None and not recent.first(data, subscription):
            return   # the same message through the topic's other subscription
        self.received[topic] += 1
        if self.bag is not None and topic in self._channels:
            stamp = self.get_clock().now().nanoseconds
            self._bag_call(lambda: self.bag.write(self._channels[topic], stamp, data))
            self.recorded[topic] += 1
        handler = self._handlers.get(topic)
        if handler is not None:
            handler[0](handler[1], data)

    def _bag_call(self, action):
        try:
            return action()
        except BagError as exc:
            self.get_logger().error(str(exc))
            self._close_bag()
            raise NodeFailure(str(exc)) from exc

    def _on_truth_cdr(self, vehicle: str, data: bytes) -> None:
        # Bytes that rclpy would refuse raise here as deserialize_message raised.
        odom = cdr.decode_odometry(data)
        self._added(vehicle, self.vehicles[vehicle].ground_truth(odom.stamp_ns, odom.position_m))

    def _on_trajectory_cdr(self, vehicle: str, data: bytes) -> None:
        try:
            samples = cdr.decode_trajectory(data, self.get_clock().now().nanoseconds)
        except MessageError:
            self.refused['trajectory'] += 1
            return
        self._added(vehicle, self.vehicles[vehicle].references(samples))

    def _on_pose_cdr(self, vehicle: str, data: bytes) -> None:
        msg = deserialize_message(data, PoseStamped)
        self._added(vehicle, self.vehicles[vehicle].references(
            [pose_reference(msg, self.get_clock().now().nanoseconds)]))

    def _on_command_cdr(self, vehicle: str, data: bytes) -> None:
        try:
            command = cdr.decode_attitude_thrust(data)
        except MessageError:
            self.refused['attitude_thrust'] += 1
            return
        self._added(vehicle, self.vehicles[vehicle].thrust(command.stamp_ns, command.thrust_n))

    def _added(self, vehicle: str, stamps: list[int]) -> None:
        """Every ``publish_every`` stamps taken, the figures so far, stamped with the last
        stamp taken (how far the recorder has got: sim_node's lockstep window). Not after
        a stop: that report is what lets a lockstep simulator fly on, and a recorder
        stopped alone takes what was sent before the stop, not the rest of the flight (it
        did, for its whole 10 s drain, when the flight was fast enough). In a fleet the
        stamp is the slowest vehicle's, once every vehicle has taken as many."""
        if not stamps:
            return
        self._consumed[vehicle] += len(stamps)
        slowest = min(self._consumed.values())
        if slowest - self._published_at >= self.publish_every and not stop.requested():
            self._published_at = slowest - slowest % self.publish_every
            self._publish(min(m.consumed_stamp_ns for m in self.vehicles.values()))

    def activity(self) -> int:
        """Messages received so far (the drain at shutdown waits for this to settle)."""
        return sum(self.received.values())

    # -- output ----------------------------------------------------------------------------
    def _publish(self, stamp: int) -> None:
        """The figures so far: one status per vehicle (``fmfc_ros/tracking``, or
        ``fmfc_ros/tracking/<vehicle>`` in a fleet)."""
        statuses = []
        for vehicle, stamped in self.vehicles.items():
            r = stamped.metrics.result()
            name = f'fmfc_ros/tracking/{vehicle}' if vehicle else 'fmfc_ros/tracking'
            statuses += metrics_message(stamp, name, {
                'ise': r.ise, 'isci': r.isci, 'samples': r.samples,
                'rms_error_x_m': r.rms_error_m[0], 'rms_error_y_m': r.rms_error_m[1],
                'rms_error_z_m': r.rms_error_m[2]}).status
        msg = metrics_message(stamp, '', {})
        msg.status = statuses
        self.publisher.publish(msg)

    def _flush(self) -> None:
        if self.bag is not None and not self.bag.closed:
            self._bag_call(self.bag.flush)

    def _close_bag(self) -> None:
        if self.bag is not None and not self.bag.closed:
            try:
                self.bag.close()
                self.get_logger().info(f'bag written to {self.bag.path}')
            except BagError as exc:
                self.get_logger().error(str(exc))

    def summary(self) -> dict:
        topics = {t: {'received': n, 'recorded': self.recorded.get(t, 0)}
                  for t, n in sorted(self.received.items())}
        fleet = self.settings.vehicles
        figures = ({'vehicles': {v: m.summary() for v, m in self.vehicles.items()}} if fleet
                   else self.stamped.summary())
        return {**figures, 'refused': dict(self.refused), 'topics': topics,
                'bag': str(self.bag.path) if self.bag is not None else None,
                'drain': self.drain}

    def shutdown(self) -> None:
        if any(self._consumed.values()):
            self._publish(min(m.consumed_stamp_ns for m in self.vehicles.values()))
        self._close_bag()
        if self.summary_path:
            path = Path(self.summary_path)
            path.write_text(json.dumps(self.summary(), indent=2) + '\n')
            self.get_logger().info(f'summary written to {path}')


def spin_and_drain(node: MetricsRecorderNode, quiet_s: float = 0.3, limit_s: float = 10.0) -> None:
    """Spin until SIGINT/SIGTERM, then until the executor has found nothing to take for
    ``quiet_s`` (``limit_s`` at most), so the bag holds everything that was sent before
    the stop.

    Quiet is counted in the executor's returns without a message, not in wall time since
    the last message: on a loaded machine this process can be descheduled for longer than
    ``quiet_s`` with messages still queued (inside a timer's callback, say), and a
    wall-clock rule would then stop before taking them. It ends after enough such returns
    in a row (``quiet_s`` in waits of 0.05 s) that also spent ``quiet_s`` in all: a timer
    that cuts the waits short (the start handshake's, every 0.02 s, in a node that never
    met its peers) no longer keeps it draining until ``limit_s`` (10.4 s from SIGINT to
    exit for a recorder run on its own, measured; the waits it cut counted for nothing).

    ``node.drain`` says how it ended: ``quiet``, or ``limit`` with a warning (its inputs
    were still arriving, so the bag ends at an arbitrary point after the stop)."""
    executor = make_executor()
    executor.add_node(node)
    while not stop.requested():
        executor.spin_once(timeout_sec=0.1)
    drain(node, executor, quiet_s, limit_s)
    executor.remove_node(node)


def drain(node: MetricsRecorderNode, executor, quiet_s: float = 0.3, limit_s: float = 10.0) -> None:
    """``spin_and_drain``'s second half: spin ``executor`` until it has found nothing for
    the recorder to take for ``quiet_s`` (``limit_s`` at most); also what a container runs
    after the simulator's loop or a stop (``fmfc_ros.nodes.container``)."""
    deadline = time.monotonic() + limit_s
    wait_s = 0.05
    empty_returns_needed = max(1, math.ceil(quiet_s / wait_s))
    empty_returns, quiet_spent_s = 0, 0.0
    started_s, taken_before = time.monotonic(), node.activity()
    while ((empty_returns < empty_returns_needed or quiet_spent_s < quiet_s)
           and time.monotonic() < deadline):
        before, started = node.activity(), time.monotonic()
        executor.spin_once(timeout_sec=wait_s)
        if node.activity() != before:
            empty_returns, quiet_spent_s = 0, 0.0
        else:
            empty_returns += 1
            quiet_spent_s += time.monotonic() - started
    quiet = empty_returns >= empty_returns_needed and quiet_spent_s >= quiet_s
    node.drain = {'ended_by': 'quiet' if quiet else 'limit',
                  'wall_s': round(time.monotonic() - started_s, 3),
                  'messages': node.activity() - taken_before}
    if not quiet:
        node.get_logger().warning(
            f'messages still arriving {limit_s:g} s after the stop '
            f"({node.drain['messages']} taken meanwhile): the bag ends there")


def main(args=None) -> int:
    return run_node(MetricsRecorderNode, args, spin=spin_and_drain)
