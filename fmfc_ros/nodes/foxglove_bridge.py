"""foxglove_bridge: the flight, live in Foxglove (docs/foxglove.md).

A Foxglove WebSocket server (``foxglove-sdk``, bound to ``host``:``port``) inside a ROS
node of the graph:

- every topic of the graph (``serve_include`` / ``serve_exclude``), discovered as its
  publishers appear, is a channel in native ROS 2 form: the CDR bytes as received, with
  the ``ros2msg`` schema the bags carry (``fmfc_ros.bag.msgdefs``). A topic is
  subscribed only while a viewer subscribes to its channel (and ``subscription_linger_s``
  after), best effort and volatile, so the bridge never holds a publisher back, and it is
  no lockstep participant;
- the server's time is the sim time (Time capability, from ``/clock``), and each message
  goes out stamped with the sim time it arrived at;
- ``scene_topic``: the 3D view (``fmfc_ros.foxglove.scene``) as ``foxglove.SceneUpdate``
  (protobuf, the SDK's encoding for its own schemas);
- parameters (Parameters capability): those of ``parameter_nodes``, named
  ``/<ns>/<node>.<parameter>``, read with the nodes' own rcl_interfaces services and kept
  current from ``/parameter_events``; a client's setParameters goes through the node's
  SetParameters service, and a refusal comes back as an error status with the node's
  reason (the protocol's parameterValues has no field for one);
- client publishing (ClientPublish): only to ``client_topics``, in ``cdr`` or ``json``,
  republished into ROS as the message type of the topic; any other channel is refused
  with one log line and an error status;
- who may steer (``client_control``, ``fmfc_ros.foxglove.rules.control_policy``): on a
  loopback address clients may publish and set parameters; on any other address the
  bridge is read-only (no ClientPublish, parameter sets refused naming
  ``--foxglove-control``) unless ``client_control`` is ``allow``, which it then says in
  one warning line at start.

Work the SDK hands over on its own threads (client publishing, setParameters) is done on
the node's thread, which looks for it every ``INBOX_PERIOD_S``.
"""
from __future__ import annotations

import logging
import queue
import re
import threading
import time
from typing import Any, Callable

import foxglove
from foxglove import Parameter, ParameterType, Schema
from foxglove.channels import SceneUpdateChannel
from foxglove.websocket import Capability, StatusLevel
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.msg import ParameterType as RosType
from rcl_interfaces.msg import ParameterValue as RosValue
from rcl_interfaces.msg import Parameter as RosParameter
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.qos import qos_profile_parameter_events
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.messages import cdr

from fmfc_ros.foxglove import scene as core
from fmfc_ros.bag.msgdefs import MessageDefinitionError, full_text, starts_with_stamp
from fmfc_ros.foxglove.rules import (PARAMETER_KINDS, FloodGuard, ParameterValueError,
                                  SubscriptionPlan, BridgeSettings, client_channel_refusal,
                                  client_pose_z_m, client_stamp_ns, coerce_parameter,
                                  foxglove_parameter_name,
                                  split_parameter_name, websocket_url)
from fmfc_ros.messages.from_json import message_from_json
from fmfc_ros.model.control_period import StampLead
from fmfc_ros.runtime.node import FmfcNode
from fmfc_ros.runtime.process import run_node
from fmfc_ros.runtime.qos import viewer_qos
from fmfc_ros.params.files import ParameterError
from fmfc_ros.loops.reference import reference_trajectory
from fmfc_ros.messages.wire import MessageError, from_time, pose_reference, reference_samples, to_time

#: Wall time between two looks at the work handed over by the SDK's threads.
INBOX_PERIOD_S = 0.01
#: The message type of each topic a client may publish to (keys of topics.*).
CLIENT_TYPES = {'pose': PoseStamped, 'trajectory': MultiDOFJointTrajectory}
_KIND_NAMES = {getattr(RosType, f'PARAMETER_{k.upper()}'): k for k in PARAMETER_KINDS}
_VALUE_FIELDS = {'bool': 'bool_value', 'integer': 'integer_value', 'double': 'double_value',
                 'string': 'string_value', 'byte_array': 'byte_array_value',
                 'bool_array': 'bool_array_value', 'integer_array': 'integer_array_value',
                 'double_array': 'double_array_value', 'string_array': 'string_array_value'}


def plain_value(value: RosValue) -> tuple[str | None, Any]:
    """(kind, Python value) of an rcl_interfaces ParameterValue (kind None: not set)."""
    kind = _KIND_NAMES.get(value.type)
    if kind is None:
        return None, None
    raw = getattr(value, _VALUE_FIELDS[kind])
    if kind == 'byte_array':
        return kind, b''.join(raw)
    return kind, list(raw) if kind.endswith('_array') else raw


def ros_value(kind: str, value: Any) -> RosValue:
    out = RosValue(type=getattr(RosType, f'PARAMETER_{kind.upper()}'))
    if kind == 'byte_array':
        value = [bytes([b]) for b in value]
    setattr(out, _VALUE_FIELDS[kind], value)
    return out


def foxglove_parameter(name: str, kind: str | None, value: Any) -> Parameter:
    if kind == 'double':
        return Parameter(name, value=float(value), type=ParameterType.Float64)
    if kind == 'double_array':
        return Parameter(name, value=[float(v) for v in value], type=ParameterType.Float64Array)
    if kind == 'byte_array':
        return Parameter(name, value=bytes(value), type=ParameterType.ByteArray)
    return Parameter(name, value=value)


class RemoteParameters:
    """A node's parameters as its own services report them, kept current from
    /parameter_events. Reads are safe from any thread."""

    def __init__(self, node: FmfcNode, fqn: str, on_change: Callable[[str, list[str]], None]):
        self.fqn = fqn
        self._on_change = on_change
        self._list = node.create_client(ListParameters, f'{fqn}/list_parameters')
        self._get = node.create_client(GetParameters, f'{fqn}/get_parameters')
        self.setter = node.create_client(SetParameters, f'{fqn}/set_parameters')
        self._lock = threading.Lock()
        self._values: dict[str, tuple[str | None, Any]] = {}
        self.loaded = False
        self._asked = False

    def poll(self) -> None:
        """Fetch every parameter once the node's services are there (node thread)."""
        if self.loaded or self._asked or not self._list.service_is_ready():
            return
        self._asked = True
        self._list.call_async(ListParameters.Request()).add_done_callback(self._listed)

    def _listed(self, future) -> None:
        names = list(future.result().result.names)
        self._get.call_async(GetParameters.Request(names=names)).add_done_callback(
            lambda f: self._got(names, f))

    def _got(self, names: list[str], future) -> None:
        values = future.result().values
        with self._lock:
            self._values.update({n: plain_value(v) for n, v in zip(names, values)})
            self.loaded = True
        self._on_change(self.fqn, names)

    def event(self, msg: ParameterEvent) -> None:
        if msg.node != self.fqn or not self.loaded:
            return
        changed = []
        with self._lock:
            for p in list(msg.new_parameters) + list(msg.changed_parameters):
                self._values[p.name] = plain_value(p.value)
                changed.append(p.name)
            for p in msg.deleted_parameters:
                self._values.pop(p.name, None)
        if changed:
            self._on_change(self.fqn, changed)

    def values(self) -> dict[str, tuple[str | None, Any]]:
        with self._lock:
            return dict(self._values)

    def get(self, name: str) -> tuple[str | None, Any] | None:
        with self._lock:
            return self._values.get(name)

    def remember(self, name: str, kind: str, value: Any) -> None:
        with self._lock:
            self._values[name] = (kind, value)


class _SdkLogHandler(logging.Handler):
    """The SDK's warnings and errors (a client's malformed or oversized frames, a broken
    connection) as this node's log lines: one per kind every 2 s with a count, and one
    per client for the errors of a dropped connection (sending to it and receiving from
    it both fail when it goes)."""

    _CONNECTION = re.compile(r'Error (?:sending|receiving) .*client (\S+): ')

    def __init__(self, node: FmfcNode) -> None:
        super().__init__(logging.WARNING)
        self._node = node

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        connection = self._CONNECTION.search(text)
        kind = (f'connection {connection.group(1)}' if connection
                else re.sub(r'[0-9a-fA-F.:\[\]]{2,}', '#', text)[:80])
        self._node.rejections(f'sdk-{kind}', f'Foxglove server: {text}',
                              'error' if record.levelno >= logging.ERROR else 'warning')


class FoxgloveBridgeNode(FmfcNode):
    executable = 'foxglove_bridge'

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.params = params
        self.settings = settings = BridgeSettings.from_params(params, self.where)
        self.serves = settings.serves
        #: The vehicles drawn: '' for this namespace's one, a fleet's names otherwise.
        self.vehicles = settings.vehicles or ('',)
        self.scenes = {v: core.FlightScene(core.SceneSettings.from_params(
            self._airframe_params(params, i), self.where), v) for i, v in enumerate(self.vehicles)}
        self.scene = self.scenes[self.vehicles[0]]
        self._stamp_lead = StampLead.from_params(params, self.where)
        self._timeout_s = settings.service_timeout_s
        self._now_ns = 0
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._scene_full = threading.Event()
        self._plan = SubscriptionPlan(settings.subscription_linger_s)
        self._flood = FloodGuard(settings.flood_requests_per_s)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.channels: dict[str, foxglove.Channel] = {}
        self._types: dict[str, str] = {}
        self._ros_subscriptions: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._stamped: set[str] = set()      # topics whose CDR starts with the stamp
        self._handlers: dict[str, Callable[[bytes], None]] = {'/clock': self._on_clock}
        for key, handler in (('ground_truth', self._on_truth), ('wind_speed', self._on_wind),
                             ('trajectory', self._on_trajectory), ('pose', self._on_pose)):
            for vehicle in self.vehicles:
                self._handlers[self._vehicle_topic(vehicle, key)] = (
                    lambda data, h=handler, v=vehicle: h(self.scenes[v], data))

        # Client publishing: the publishers exist from the start, so they are matched
        # before a client's first message (a writer's first samples before a match are lost).
        for key in settings.client_topics:
            if key not in CLIENT_TYPES:
                raise ParameterError(f'parameter \'client_topics\': {key!r}; accepted: '
                                     f'{", ".join(CLIENT_TYPES)}')
        self._client_publishers = {
            self._vehicle_topic(v, key): (CLIENT_TYPES[key], self.create_publisher(
                CLIENT_TYPES[key], self._vehicle_topic(v, key), self.output_qos()))
            for key in settings.client_topics for v in self.vehicles}
        self._client_allowed = {t: f'{c.__module__.split(".")[0]}/msg/{c.__name__}'
                                for t, (c, _) in self._client_publishers.items()}
        self._client_channels: dict[tuple[int, int], tuple[str, str]] = {}
        self._client_lock = threading.Lock()

        # Parameters of the served nodes, and the trajectory generator's for the path ahead.
        own = self.get_namespace().rstrip('/')
        spaces = {v: f'/{v}' if v else own for v in self.vehicles}
        self.remote = {f'{ns}/{name}': RemoteParameters(self, f'{ns}/{name}', self._changed)
                       for ns in spaces.values() for name in settings.parameter_nodes}
        self._generators = {v: RemoteParameters(
            self, f'{ns}/trajectory_generator',
            lambda fqn, names, v=v: self._generator_changed(v, fqn, names))
            for v, ns in spaces.items()}
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 qos_profile_parameter_events)

        self._sdk_log = _SdkLogHandler(self)
        sdk_logger = logging.getLogger('foxglove')
        sdk_logger.addHandler(self._sdk_log)
        sdk_logger.setLevel(logging.WARNING)
        sdk_logger.propagate = False
        self._fg_context = foxglove.Context()
        host, port = settings.host, settings.port
        # Read-only (client_control): no ClientPublish, so the SDK itself refuses a client's
        # channel (with its own words, calling no listener); parameter reads stay, sets are
        # refused below. A client is told once, at its first subscription, what it may do.
        self._told: set[int] = set()
        capabilities = [Capability.Time, Capability.Parameters] + (
            [Capability.ClientPublish] if settings.control.allowed else [])
        try:
            self.server = foxglove.start_server(
                name=f'fmfc_ros {self.get_fully_qualified_name()}', host=host, port=port,
                capabilities=capabilities,
                server_listener=self, supported_encodings=['cdr', 'json'], context=self._fg_context)
        except Exception as exc:   # the SDK raises its own error types
            raise ParameterError(f'cannot serve Foxglove on {websocket_url(host, port)}: '
                                 f'{exc}') from exc
        self.url = websocket_url(host, self.server.port)
        self.scene_channel = SceneUpdateChannel(settings.scene_topic, context=self._fg_context)
        # rclpy's EventsExecutor takes no guard conditions: the node looks at its inbox on
        # a short timer instead (an idle look costs a few microseconds).
        self.create_timer(INBOX_PERIOD_S, self._drain_inbox, clock=self._steady)
        self._discover()
        self.create_timer(settings.discovery_period_s, self._discover, clock=self._steady)
        self.get_logger().info(f'serving Foxglove on {self.url}')
        if settings.control.exposed:
            self.get_logger().warning(
                f'Foxglove clients that reach {self.url} may steer the flight: publish to '
                f'{", ".join(sorted(self._client_allowed)) or "no topic"} and set the parameters '
                f'of {", ".join(sorted(self.remote)) or "no node"} (client_control: '
                f'{settings.client_control_setting}; docs/security.md)')
        elif not settings.control.allowed:
            self.get_logger().info(f'read-only: Foxglove clients may watch, not steer '
                                   f'({settings.control.refusal("steering")})')

    # -- topics ------------------------------------------------------------------------------
    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self._skipped or len(types) != 1:
                continue
            if not self.serves(topic) or topic == self.settings.scene_topic:
                self._skipped.add(topic)
                continue
            try:
                schema = full_text(types[0])
            except MessageDefinitionError as exc:
                self._skipped.add(topic)
                self.get_logger().warning(f'not serving {topic}: {exc}')
                continue
            self._types[topic] = types[0]
            if starts_with_stamp(types[0]):
                self._stamped.add(topic)
            self.channels[topic] = foxglove.Channel(
                topic, message_encoding='cdr', context=self._fg_context,
                schema=Schema(name=types[0], encoding='ros2msg', data=schema.encode()))
        for remote in (*self.remote.values(), *self._generators.values()):
            remote.poll()
        self._reconcile()

    def _reconcile(self) -> None:
        """Subscribe what viewers want (and the scene's and clock's inputs), drop the rest."""
        wanted = {t for t, channel in self.channels.items() if channel.has_sinks()}
        wanted |= {t for t in self._handlers if t in self._types or t == '/clock'}
        add, drop = self._plan.update(wanted, self._ros_subscriptions, time.monotonic())
        for topic in add:
            msg_type = self._message_class(topic)
            if msg_type is None:
                continue
            self._ros_subscriptions[topic] = self.create_subscription(
                msg_type, topic, lambda data, t=topic: self._on_raw(t, data),
                viewer_qos(self._qos), raw=True)
        for topic in drop:
            self.destroy_subscription(self._ros_subscriptions.pop(topic))

    def _message_class(self, topic: str):
        from fmfc_ros.messages.types import message_class
        type_name = self._types.get(topic, 'rosgraph_msgs/msg/Clock' if topic == '/clock' else None)
        return message_class(type_name) if type_name else None

    def _on_raw(self, topic: str, data: bytes) -> None:
        handler = self._handlers.get(topic)
        if handler is not None:
            try:
                handler(data)
            except MessageError as exc:
                self.rejections(f'input-{topic}', f'{topic}: message ignored: {exc}')
        channel = self.channels.get(topic)
        if channel is not None and channel.has_sinks():
            channel.log(data, log_time=self._log_time(topic, data))

    def _log_time(self, topic: str, data: bytes) -> int:
        """A message's own stamp (the sim time it is for) when it has one, else the sim
        time it arrived at."""
        if topic in self._stamped:
            try:
                return max(0, cdr.decode_header_stamp(data))
            except MessageError:
                pass
        return self._now_ns

    # -- time and the scene ------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        now = cdr.decode_clock(data)
        self._now_ns = now
        self.server.broadcast_time(now)
        if self.scene_channel.has_sinks() and self.scene.due(now):
            full = self._scene_full.is_set()
            self._scene_full.clear()
            updates = [scene.all_entities(now) if full else scene.update(now)
                       for scene in self.scenes.values()]
            update = core.SceneUpdate(tuple(e for u in updates for e in u.entities),
                                      tuple(d for u in updates for d in u.deletions))
            self.scene_channel.log(scene_message(update), log_time=now)

    def _vehicle_topic(self, vehicle: str, key: str) -> str:
        """Topic ``key`` of ``vehicle`` (a fleet's, under ``/<vehicle>/``), full name."""
        topic = self.topic(key)
        return f'/{vehicle}/{topic}' if vehicle and not topic.startswith('/') else \
            self.resolve_topic_name(topic)

    def _airframe_params(self, params, index: int):
        """The parameters the view of vehicle ``index`` is drawn from: this node's, with the
        fleet's airframe for it (``fleet.airframes``)."""
        airframes = self.settings.airframes
        if not airframes:
            return params
        from fmfc_ros.graph.node_types import merged_parameters
        drawn = merged_parameters('foxglove_bridge', '', {'vehicle_name': airframes[index]})
        return {**params, **{k: v for k, v in drawn.items() if k.startswith('vehicle')}}

    def _on_truth(self, scene, data: bytes) -> None:
        odom = cdr.decode_odometry(data)
        scene.truth(odom.stamp_ns, odom.position_m, odom.orientation_wxyz)

    def _on_wind(self, scene, data: bytes) -> None:
        v = deserialize_message(data, Vector3Stamped).vector
        scene.wind((v.x, v.y, v.z))

    def _on_trajectory(self, scene, data: bytes) -> None:
        msg = deserialize_message(data, MultiDOFJointTrajectory)
        scene.references(reference_samples(msg, self._now_ns))

    def _on_pose(self, scene, data: bytes) -> None:
        scene.references([pose_reference(deserialize_message(data, PoseStamped), self._now_ns)])

    # -- parameters --------------------------------------------------------------------------
    def _on_parameter_event(self, msg: ParameterEvent) -> None:
        for remote in (*self.remote.values(), *self._generators.values()):
            remote.event(msg)

    def _changed(self, fqn: str, names: list[str]) -> None:
        values = self.remote[fqn].values()
        self.server.publish_parameter_values([
            foxglove_parameter(foxglove_parameter_name(fqn, n), *values[n])
            for n in names if n in values and values[n][0] is not None])

    def _generator_changed(self, vehicle: str, fqn: str, names: list[str]) -> None:
        if not any(n == 'trajectory' or n.startswith('trajectories.') or
                   n == 'trajectory_offset_m' for n in names):
            return
        params = {n: v for n, (_, v) in self._generators[vehicle].values().items()}
        scene = self.scenes[vehicle]
        try:
            trajectory = reference_trajectory(params, fqn)
        except (KeyError, ParameterError, ValueError) as exc:
            self.get_logger().warning(f'path ahead from the queued references only: {exc}')
            scene.follow(None)
            return
        scene.follow(trajectory.sample)

    # Listener callbacks run on the SDK's threads.
    def on_get_parameters(self, client, param_names: list[str], request_id=None) -> list:
        out = []
        for fqn, remote in self.remote.items():
            for name, (kind, value) in sorted(remote.values().items()):
                full = foxglove_parameter_name(fqn, name)
                if kind is not None and (not param_names or full in param_names):
                    out.append(foxglove_parameter(full, kind, value))
        return out

    def on_set_parameters(self, client, parameters: list, request_id=None) -> list:
        if not self.settings.control.allowed:
            return self._refuse_sets(parameters)
        out = []
        for p in parameters:
            where = split_parameter_name(p.name, self.remote)
            if where is None:
                self._status(f'setParameters {p.name}: no such parameter (served: '
                             f'{", ".join(n + ".*" for n in self.remote)})', p.name)
                continue
            fqn, name = where
            remote = self.remote[fqn]
            current = remote.get(name)
            if current is None or current[0] is None:
                self._status(f'setParameters {p.name}: {fqn} has no parameter {name!r}', p.name)
                continue
            kind = current[0]
            try:
                value = coerce_parameter(kind, p.get_value(), p.name)
            except ParameterValueError as exc:
                self._status(f'setParameters {p.name} refused: {exc}', p.name)
                out.append(foxglove_parameter(p.name, *current))
                continue
            result = self._on_node_thread(lambda r=remote, n=name, k=kind, v=value:
                                          self._set_remote(r, n, k, v))
            if result is None:
                self._status(f'setParameters {p.name}: {fqn} did not answer within '
                             f'{self._timeout_s:g} s', p.name)
            elif not result.successful:
                self._status(f'setParameters {p.name} refused by {fqn}: {result.reason}', p.name)
            else:
                remote.remember(name, kind, value)
                current = (kind, value)
                self.get_logger().info(f'a Foxglove client set {p.name} = {value!r}')
            out.append(foxglove_parameter(p.name, *current))
        return out

    def _refuse_sets(self, parameters: list) -> list:
        """Read-only: every set refused with the option that allows it; the values stay."""
        out = []
        for p in parameters:
            self._status(self.settings.control.refusal(f'setParameters {p.name}'), p.name)
            where = split_parameter_name(p.name, self.remote)
            current = self.remote[where[0]].get(where[1]) if where is not None else None
            if current is not None and current[0] is not None:
                out.append(foxglove_parameter(p.name, *current))
        return out

    def _set_remote(self, remote: RemoteParameters, name: str, kind: str, value: Any):
        request = SetParameters.Request(parameters=[RosParameter(name=name,
                                                                 value=ros_value(kind, value))])
        return remote.setter.call_async(request), lambda result: result.results[0]

    def _status(self, message: str, key: str) -> None:
        self.get_logger().warning(message)
        self.server.publish_status(message, StatusLevel.Error, f'parameter:{key}')

    def _on_node_thread(self, start: Callable[[], tuple[Any, Callable[[Any], Any]]]):
        """Run ``start`` (which returns a future and how to read its result) on the node's
        thread and wait for the result up to service_timeout_s (None: no answer)."""
        done = threading.Event()
        box: list[Any] = []

        def job() -> None:
            future, read = start()
            future.add_done_callback(lambda f: (box.append(read(f.result())), done.set()))
        self._inbox.put(job)
        return box[0] if done.wait(self._timeout_s) and box else None

    def _drain_inbox(self) -> None:
        while True:
            try:
                job = self._inbox.get_nowait()
            except queue.Empty:
                return
            job()

    # -- viewers -----------------------------------------------------------------------------
    def on_subscribe(self, client, channel) -> None:
        if channel.topic == self.settings.scene_topic:
            self._scene_full.set()
        self._note_request(client)
        if not self.settings.control.allowed and client.id not in self._told:
            self._told.add(client.id)
            self.server.publish_status(self.settings.control.refusal(
                'client publishing and parameter sets'), StatusLevel.Warning, 'read-only')

    def on_unsubscribe(self, client, channel) -> None:
        self._note_request(client)

    def _note_request(self, client) -> None:
        if self._flood.note(client.id, time.monotonic()):
            self.get_logger().warning(
                f'Foxglove client {client.id} floods subscribe/unsubscribe requests (more than '
                f'{self._flood.limit:g} a second): its subscriptions reach ROS only every '
                f'{self.settings.discovery_period_s:g} s and linger '
                f'{self.settings.subscription_linger_s:g} s')

    # -- client publishing -------------------------------------------------------------------
    def on_client_advertise(self, client, channel) -> None:
        refusal = client_channel_refusal(channel.topic, channel.encoding,
                                         channel.schema_name or '', self._client_allowed)
        if refusal is not None:
            self.get_logger().warning(f'Foxglove client {client.id}: {refusal}')
            self.server.publish_status(refusal, StatusLevel.Error, f'client-channel:{channel.id}')
            return
        with self._client_lock:
            self._client_channels[(client.id, channel.id)] = (channel.topic, channel.encoding)

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        with self._client_lock:
            self._client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        with self._client_lock:
            accepted = self._client_channels.get((client.id, client_channel_id))
        if accepted is None:
            self.rejections(f'client-data-{client.id}', f'Foxglove client {client.id}: message '
                            f'on refused channel {client_channel_id} ignored')
            return
        topic, encoding = accepted
        self._inbox.put(lambda: self._republish(client.id, topic, encoding, bytes(data)))

    def _republish(self, client_id: int, topic: str, encoding: str, data: bytes) -> None:
        msg_type, publisher = self._client_publishers[topic]
        try:
            if encoding == 'json':
                msg = message_from_json(msg_type, data, topic)
            else:
                try:
                    msg = deserialize_message(data, msg_type)
                except Exception as exc:   # rclpy raises its own error types
                    raise MessageError(f'{topic}: not a CDR {msg_type.__name__} ({exc})') from None
        except MessageError as exc:
            self.rejections(f'client-message-{client_id}', f'Foxglove client {client_id}: '
                            f'message refused: {exc}')
            self.server.publish_status(f'message refused: {exc}', StatusLevel.Error,
                                       f'client-message:{client_id}')
            return
        stamp = from_time(msg.header.stamp)
        fixed = client_stamp_ns(stamp, self._now_ns, self._stamp_lead.lead_ns)
        if fixed != stamp:
            msg.header.stamp = to_time(fixed)
        if isinstance(msg, PoseStamped):
            msg.pose.position.z = client_pose_z_m(msg.pose.position.z,
                                                  self.settings.client_pose_height_m)
        publisher.publish(msg)

    # -- life cycle --------------------------------------------------------------------------
    def shutdown(self) -> None:
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
        logging.getLogger('foxglove').removeHandler(self._sdk_log)


# -- entity descriptions -> foxglove.SceneUpdate --------------------------------------------
def _fg_pose(position, orientation_wxyz):
    from foxglove.messages import Pose, Quaternion, Vector3
    w, x, y, z = orientation_wxyz
    return Pose(position=Vector3(x=position[0], y=position[1], z=position[2]),
                orientation=Quaternion(x=x, y=y, z=z, w=w))


def _fg_color(rgba):
    from foxglove.messages import Color
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def scene_message(update: core.SceneUpdate):
    """The SDK's SceneUpdate for ``update``."""
    from foxglove.messages import (ArrowPrimitive, CubePrimitive, CylinderPrimitive,
                                   LinePrimitive, Point3, SceneEntity, SceneEntityDeletion,
                                   SceneUpdate, SpherePrimitive, Timestamp, Vector3)
    entities = []
    for entity in update.entities:
        parts: dict[str, list] = {'cubes': [], 'spheres': [], 'cylinders': [], 'arrows': [],
                                  'lines': []}
        for p in entity.primitives:
            if isinstance(p, core.Cube):
                parts['cubes'].append(CubePrimitive(
                    pose=_fg_pose(p.position_m, p.orientation_wxyz),
                    size=Vector3(x=p.size_m[0], y=p.size_m[1], z=p.size_m[2]),
                    color=_fg_color(p.color)))
            elif isinstance(p, core.Sphere):
                parts['spheres'].append(SpherePrimitive(
                    pose=_fg_pose(p.position_m, core.IDENTITY),
                    size=Vector3(x=p.diameter_m, y=p.diameter_m, z=p.diameter_m),
                    color=_fg_color(p.color)))
            elif isinstance(p, core.Cylinder):
                parts['cylinders'].append(CylinderPrimitive(
                    pose=_fg_pose(p.position_m, p.orientation_wxyz),
                    size=Vector3(x=p.diameter_m, y=p.diameter_m, z=p.height_m),
                    bottom_scale=1.0, top_scale=1.0, color=_fg_color(p.color)))
            elif isinstance(p, core.Arrow):
                parts['arrows'].append(ArrowPrimitive(
                    pose=_fg_pose(p.position_m, p.orientation_wxyz),
                    shaft_length=p.shaft_length_m, shaft_diameter=p.shaft_diameter_m,
                    head_length=p.head_length_m, head_diameter=p.head_diameter_m,
                    color=_fg_color(p.color)))
            elif isinstance(p, core.Line):
                parts['lines'].append(LinePrimitive(
                    pose=_fg_pose((0.0, 0.0, 0.0), core.IDENTITY), thickness=p.thickness_m,
                    scale_invariant=False, color=_fg_color(p.color),
                    points=[Point3(x=q[0], y=q[1], z=q[2]) for q in p.points_m]))
        sec, nsec = divmod(entity.stamp_ns, 1_000_000_000)
        entities.append(SceneEntity(timestamp=Timestamp(sec, nsec), frame_id=entity.frame_id,
                                    id=entity.id, frame_locked=False, **parts))
    deletions = [SceneEntityDeletion(id=i) for i in update.deletions]
    return SceneUpdate(entities=entities, deletions=deletions)


def main(args=None) -> int:
    return run_node(FoxgloveBridgeNode, args)
