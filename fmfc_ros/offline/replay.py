"""``fmfc bag replay``: a recorded run's inputs through a position controller, in process.

The odometry (``odometry_sensor1/odometry``), the references (``command/trajectory``,
``command/pose``) and ``/clock`` of a bag go, in the order and at the (log) times the
recorder received them, through a ``PositionLoop`` of the controller asked for (with the
recorded run's position_controller parameters, ``controller_type`` replaced) and an
``AttitudeLoop`` (the recorded attitude_controller parameters), exactly as the two nodes
process them (``ReplayLoop``):

- odometry: only samples of control instants (stamp a multiple of the control period),
  converted as the nodes convert them, paired with the reference of their stamp by the
  nodes' own ``StampedPairing``: a sample is processed once the references received so
  far cover its stamp (``PositionLoop.reference_ready``), or at the end of the bag (the
  node's ``input_timeout_s``, counted there in wall time, has no meaning here). Samples
  that arrive while one waits queue behind it (the pairing's rule), so every sample is
  flown in stamp order even where the recorder, another reader, received a reference
  after later odometry (a repair of a lost packet reaches readers at different times). Exact
  repeats (latched publishers send their last sample again when a subscriber matches)
  are ignored as the pairing ignores them; a stamp more than ``loop.max_stamp_lead_s``
  ahead of the clock is refused as the node refuses it.
- references: queued with the recorder's log time as the time of receipt (what "now" is
  for a zero-stamped multi-point trajectory);
- ``/clock``: the loops' ``tick`` (failsafes on stale odometry);
- each command goes to the attitude loop as the attitude node receives it (through the
  JointState wire format), and the attitude loop steps with the same odometry.

It is open loop: the vehicle flew the recorded commands, not the replayed ones. The
replay bag (``replay_bag``) therefore holds the replayed ``command/attitude_thrust``,
``command/motor_speed`` and both controllers' ``state``, with the recorded ground truth,
odometry, references and /clock copied as recorded: its metrics (``fmfc bag metrics``)
are the recorded flight's ISE with the replayed thrust's ISCI. ``compare`` matches
replayed and recorded commands by stamp.
"""
from __future__ import annotations

import json
import math
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from fmfc_ros.messages import cdr
from fmfc_ros.bag.reader import BagReader
from fmfc_ros.bag.writer import BagError, BagWriter, TopicInfo, qos_dict
from fmfc_ros.loops.attitude import AttitudeLoop
from fmfc_ros.loops.position import PositionLoop
from fmfc_ros.loops.pairing import StampedPairing
from fmfc_ros.graph.node_types import node_type
from fmfc_ros.model.control_period import StampLead
from fmfc_ros.model.samples import (AttitudeThrustCommand, MotorSpeedCommand, OdometrySample,
                              ReferenceSample)
from fmfc_ros.messages.wire import MessageError, cdr_header_stamp_ns, rotor_names

OPEN_LOOP_NOTE = ('open loop: the vehicle flew the recorded commands, not these; the replay bag '
                  'holds the recorded ground truth and references, so its ISE is the recorded '
                  "flight's and its ISCI the replayed thrust's")
COMMAND_CHANNELS = ('roll', 'pitch', 'yaw', 'thrust')


@dataclass(frozen=True)
class Output:
    """Something a controller node would have published: ``kind`` is the topic key."""

    kind: str                  # attitude_thrust | motor_speed | controller_state | attitude_state
    stamp_ns: int
    value: Any                 # the command, or (names, values) of a state


class ReplayLoop:
    """The position and attitude controller nodes' processing, without the nodes."""

    def __init__(self, position_params: Mapping[str, Any], attitude_params: Mapping[str, Any],
                 where: str) -> None:
        self.position = PositionLoop(position_params, f'{where} (position_controller)')
        self.attitude = AttitudeLoop(attitude_params, f'{where} (attitude_controller)')
        self.period_ns = self.position.period_ns
        self.pairing = StampedPairing(self.position.reference_ready, math.inf)
        self.stamp_lead = StampLead.from_params(position_params, f'{where} (position_controller)')
        self.now_ns = 0
        self.refused = 0

    def at_control_instant(self, stamp_ns: int) -> bool:
        return stamp_ns % self.period_ns == 0

    def odometry(self, odom: OdometrySample) -> list[Output]:
        if not self.at_control_instant(odom.stamp_ns):
            return []
        if self.stamp_lead.refusal(odom.stamp_ns, self.now_ns) or self.pairing.offer(odom):
            self.refused += 1
            return []
        return self._step()

    def references(self, samples: list[ReferenceSample]) -> list[Output]:
        self.position.references(samples)
        return self._step()

    def clock(self, now_ns: int) -> list[Output]:
        self.now_ns = now_ns
        out = []
        command = self.position.tick(now_ns)
        if command is not None:
            out += self._command(command)
        motors = self.attitude.tick(now_ns)
        if motors is not None:
            out += self._motors(motors)
        return out

    def finish(self) -> list[Output]:
        """The end of the bag: an odometry sample still waiting for its reference is
        processed with the reference in force (as the node does after input_timeout_s)."""
        self.pairing.timeout_s = 0.0
        out = self._step()
        self.pairing.timeout_s = math.inf
        return out

    def _step(self) -> list[Output]:
        """Every sample the references now cover, oldest first (as the node's step)."""
        out = []
        while True:
            odom, overdue = self.pairing.take()
            if odom is None:
                return out
            command = self.position.step(odom, overdue)
            if command is not None:
                out += self._command(command)
            motors = self.attitude.step(odom)
            if motors is not None:
                out += self._motors(motors)

    def _command(self, command: AttitudeThrustCommand) -> list[Output]:
        state = (self.position.state_names, self.position.state_values())
        # What the attitude node receives: the command through its JointState.
        self.attitude.take_command(cdr.decode_attitude_thrust(cdr.encode_attitude_thrust(command)))
        return [Output('attitude_thrust', command.stamp_ns, command),
                Output('controller_state', command.stamp_ns, state)]

    def _motors(self, motors: MotorSpeedCommand) -> list[Output]:
        state = (self.attitude.state_names, self.attitude.state_values())
        return [Output('motor_speed', motors.stamp_ns, motors),
                Output('attitude_state', motors.stamp_ns, state)]

    def drain_events(self):
        """What the loops had to say since the last call (the nodes would log it)."""
        return self.position.events.drain() + self.attitude.events.drain()


# -- the bag around it -------------------------------------------------------------------
INPUT_KEYS = ('odometry', 'trajectory', 'pose')
COPIED_KEYS = ('odometry', 'trajectory', 'pose', 'ground_truth')
OUTPUT_KEYS = {'attitude_thrust': 'position', 'controller_state': 'position',
               'motor_speed': 'attitude', 'attitude_state': 'attitude'}
DEFAULT_RELATIVE = {'odometry': 'odometry_sensor1/odometry', 'trajectory': 'command/trajectory',
                    'pose': 'command/pose', 'ground_truth': 'ground_truth/odometry',
                    'attitude_thrust': 'command/attitude_thrust',
                    'controller_state': 'position_controller/state',
                    'motor_speed': 'command/motor_speed',
                    'attitude_state': 'attitude_controller/state'}
CLOCK = '/clock'


@dataclass(frozen=True)
class RecordedRun:
    """What a bag says about the run's controller nodes."""

    namespace: str                       # '/hummingbird'
    position: dict[str, Any]
    attitude: dict[str, Any]
    run: dict[str, Any]
    #: Per node, the parameters the bag lacks (added after it was recorded): today's
    #: defaults fly in their place, and the replay says so.
    defaulted: dict[str, list[str]] = field(default_factory=dict)

    def topic(self, key: str) -> str:
        params = self.attitude if OUTPUT_KEYS.get(key) == 'attitude' else self.position
        name = params.get(f'topics.{key}', DEFAULT_RELATIVE[key])
        return name if name.startswith('/') else f'{self.namespace}/{name}'


def recorded_run(reader: BagReader) -> RecordedRun:
    config = reader.run_configuration()
    nodes = {}
    for name, values in config.items():
        if name.startswith('parameters/'):
            namespace, _, node = name.removeprefix('parameters').rpartition('/')
            nodes[node] = (namespace, values)
    missing = [n for n in ('position_controller', 'attitude_controller') if n not in nodes]
    if missing:
        raise BagError(f'{reader.path} does not hold the parameters of its '
                       f'{" and ".join(missing)} (a bag of fmfc launch has them); a replay '
                       'needs them')
    params, defaulted = {}, {}
    for node in ('position_controller', 'attitude_controller'):
        node_namespace, values = nodes[node]
        # The bag's vehicle file gives the defaults of what the bag does not hold; what
        # today's node no longer declares (a bag of an older version) is left out.
        defaults = node_type(node).defaults(node_namespace, values.get('vehicle_name'))
        defaulted[node] = sorted(set(defaults) - set(values))
        params[node] = {**defaults, **{k: v for k, v in values.items() if k in defaults}}
    return RecordedRun(nodes['position_controller'][0], params['position_controller'],
                       params['attitude_controller'], dict(config.get('run', {})),
                       {n: names for n, names in defaulted.items() if names})


def default_output(bag: Path, controller: str) -> Path:
    """Beside the bag: ``<bag>-replay-<controller>`` (a directory)."""
    bag = Path(bag)
    stem = bag.stem if bag.is_file() else bag.name
    return bag.parent / f'{stem}-replay-{controller}'


@dataclass
class ChannelDifference:
    name: str
    rms: float
    max_abs: float


@dataclass
class Comparison:
    """Replayed against recorded commands of one topic, matched by stamp."""

    channels: list[ChannelDifference]
    matched: int
    only_recorded: int
    only_replayed: int
    identical: bool            # every matched stamp equal bit for bit, none unmatched

    def as_dict(self) -> dict[str, Any]:
        return {'matched': self.matched, 'only_recorded': self.only_recorded,
                'only_replayed': self.only_replayed, 'identical': self.identical,
                'channels': {c.name: {'rms': c.rms, 'max_abs': c.max_abs}
                             for c in self.channels}}


def _bits(values: Iterable[float]) -> bytes:
    return struct.pack(f'<{len(values)}d', *values)


def compare(recorded: Mapping[int, tuple[float, ...]], replayed: Mapping[int, tuple[float, ...]],
            names: tuple[str, ...]) -> Comparison:
    both = sorted(set(recorded) & set(replayed))
    channels = []
    for i, name in enumerate(names):
        diffs = [replayed[s][i] - recorded[s][i] for s in both]
        rms = math.sqrt(sum(d * d for d in diffs) / len(diffs)) if diffs else math.nan
        worst = max((abs(d) for d in diffs), default=math.nan)
        channels.append(ChannelDifference(name, rms, worst))
    identical = (set(recorded) == set(replayed)
                 and all(_bits(recorded[s]) == _bits(replayed[s]) for s in both))
    return Comparison(channels, len(both), len(set(recorded) - set(replayed)),
                      len(set(replayed) - set(recorded)), identical)


@dataclass
class ReplayReport:
    bag: Path
    out: Path
    recorded_controller: str | None
    controller: str
    attitude_thrust: Comparison
    motor_speed: Comparison
    refused_inputs: int
    events: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {'bag': str(self.bag), 'out': str(self.out),
                'recorded_controller': self.recorded_controller, 'controller': self.controller,
                'attitude_thrust': self.attitude_thrust.as_dict(),
                'motor_speed': self.motor_speed.as_dict(),
                'refused_inputs': self.refused_inputs, 'events': self.events,
                'note': OPEN_LOOP_NOTE}


def _first_per_stamp(target: dict[int, tuple[float, ...]], stamp: int, values) -> None:
    """A stamp's first command counts (a latched repeat sends the same one again; the
    attitude node refuses a second command for a stamp it has)."""
    target.setdefault(stamp, tuple(values))


def _qos(text: str) -> list[dict[str, Any]]:
    return yaml.safe_load(text or '[]') or []


def replay_bag(bag: str | Path, controller: str, out: str | Path | None = None,
               force: bool = False) -> ReplayReport:
    """Replay ``bag`` through ``controller`` and write the replay bag (``out``, by default
    beside ``bag``; an existing one only with ``force``)."""
    bag = Path(bag)
    with BagReader(bag) as reader:
        run = recorded_run(reader)
        loop = ReplayLoop({**run.position, 'controller_type': controller}, run.attitude,
                          f'replay of {bag}')
        present = reader.topics()
        topics = {key: run.topic(key) for key in (*COPIED_KEYS, *OUTPUT_KEYS)}
        if topics['odometry'] not in present:
            raise BagError(f'{bag} has no {topics["odometry"]}: nothing to replay')
        if topics['trajectory'] not in present and topics['pose'] not in present:
            raise BagError(f'{bag} has neither {topics["trajectory"]} nor {topics["pose"]}: '
                           'no references to replay')
        target = Path(out) if out is not None else default_output(bag, controller)
        source = reader.file_path.resolve()
        if target.resolve() == source or target.resolve() in source.parents:
            raise BagError(f'--out {target} holds the bag being replayed')
        if target.exists() and not force:
            raise BagError(f'{target} exists; pass --force to overwrite it')
        writer = BagWriter(target, overwrite=force, library='fmfc_ros replay')
        try:
            _write_metadata(reader, run, controller, bag, writer)
            return _replay(reader, loop, topics, present, writer, run, controller, bag)
        except BaseException:
            try:
                writer.close()
            except BagError:
                pass
            shutil.rmtree(target, ignore_errors=True)   # no half-written replay bag
            raise


def _write_metadata(reader: BagReader, run: RecordedRun, controller: str, bag: Path,
                    writer: BagWriter) -> None:
    """The recorded records, with the run and the position controller's parameters
    saying what was replayed."""
    for name, values in reader.metadata().items():
        if name.startswith('fmfc_ros/') and name != 'fmfc_ros/run':
            writer.add_metadata(name, values)
    writer.add_metadata(f'fmfc_ros/parameters{run.namespace}/position_controller',
                        {**run.position, 'controller_type': controller})
    writer.add_metadata('fmfc_ros/run', {
        **run.run, 'controller': controller, 'mode': 'replay', 'replay_of': str(bag),
        'recorded_controller': run.run.get('controller'), 'note': OPEN_LOOP_NOTE})


class _Decoders:
    """The recorded inputs as the nodes convert them (rclpy deserialisation + wire)."""

    def __init__(self) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        from fmfc_ros.messages import wire
        self._deserialize = deserialize_message
        self._types = (Odometry, MultiDOFJointTrajectory, PoseStamped)
        self._wire = wire

    def _message(self, data: bytes, msg_type):
        try:
            return self._deserialize(data, msg_type)
        except Exception as exc:   # rclpy raises its own error types
            raise MessageError(f'not a valid {msg_type.__name__} ({exc})') from exc

    def odometry(self, data: bytes) -> OdometrySample:
        return self._wire.odometry_sample(self._message(data, self._types[0]))

    def trajectory(self, data: bytes, receive_ns: int) -> list[ReferenceSample]:
        return self._wire.reference_samples(self._message(data, self._types[1]), receive_ns)

    def pose(self, data: bytes, receive_ns: int) -> ReferenceSample:
        return self._wire.pose_reference(self._message(data, self._types[2]), receive_ns)


def _replay(reader: BagReader, loop: ReplayLoop, topics: dict[str, str], present, writer: BagWriter,
            run: RecordedRun, controller: str, bag: Path) -> ReplayReport:
    channels: dict[str, int] = {}
    copied = {topics[k] for k in COPIED_KEYS if topics[k] in present}
    if CLOCK in present:
        copied.add(CLOCK)
    for name in sorted(copied):
        info = present[name]
        channels[name] = writer.add_topic(TopicInfo(
            name, info.type, _qos(info.offered_qos_profiles), info.type_description_hash))
    offered = [qos_dict('keep_last', int(run.position.get('qos.depth', 100)), 'reliable',
                        'transient_local', 0, 0, 'automatic', 0, False)]
    for key in OUTPUT_KEYS:
        info = present.get(topics[key])
        channels[key] = writer.add_topic(TopicInfo(
            topics[key], 'sensor_msgs/msg/JointState',
            _qos(info.offered_qos_profiles) if info else offered,
            info.type_description_hash if info else ''))

    recorded = {'attitude_thrust': {}, 'motor_speed': {}}
    replayed = {'attitude_thrust': {}, 'motor_speed': {}}
    events: list[str] = [f'{node}: not in the bag, today\'s default used: {", ".join(names)}'
                         for node, names in run.defaulted.items()]

    def emit(outputs: list[Output], log_ns: int) -> None:
        for o in outputs:
            if o.kind == 'attitude_thrust':
                data = cdr.encode_attitude_thrust(o.value)
                _first_per_stamp(replayed[o.kind], o.stamp_ns, _command_values(o.value))
            elif o.kind == 'motor_speed':
                data = cdr.encode_motor_speed(o.value)
                _first_per_stamp(replayed[o.kind], o.stamp_ns, o.value.rotor_speed_rad_s)
            else:
                data = cdr.encode_state(o.stamp_ns, *o.value)
            writer.write(channels[o.kind], log_ns, data)
        events.extend(e.message for e in loop.drain_events())

    decode = _Decoders()
    command_topic, motor_topic = topics['attitude_thrust'], topics['motor_speed']
    log_ns = reader.start_ns
    for topic, log_ns, data in reader.messages((copied | {command_topic, motor_topic})
                                               & set(present)):
        if topic in copied:
            writer.write(channels[topic], log_ns, data)
        try:
            if topic == topics['odometry']:
                if loop.at_control_instant(cdr_header_stamp_ns(data)):
                    emit(loop.odometry(decode.odometry(data)), log_ns)
            elif topic == topics['trajectory']:
                emit(loop.references(decode.trajectory(data, log_ns)), log_ns)
            elif topic == topics['pose']:
                emit(loop.references([decode.pose(data, log_ns)]), log_ns)
            elif topic == CLOCK:
                emit(loop.clock(cdr.decode_clock(data)), log_ns)
            elif topic == command_topic:
                c = cdr.decode_attitude_thrust(data)
                _first_per_stamp(recorded['attitude_thrust'], c.stamp_ns, _command_values(c))
            elif topic == motor_topic:
                m = cdr.decode_motor_speed(data, loop.attitude.rotor_count)
                _first_per_stamp(recorded['motor_speed'], m.stamp_ns, m.rotor_speed_rad_s)
        except MessageError:
            loop.refused += 1      # refused, as the nodes refuse it
    emit(loop.finish(), log_ns)
    writer.close()
    return ReplayReport(bag, writer.path, run.run.get('controller'), controller,
                        compare(recorded['attitude_thrust'], replayed['attitude_thrust'],
                                COMMAND_CHANNELS),
                        compare(recorded['motor_speed'], replayed['motor_speed'],
                                rotor_names(loop.attitude.rotor_count)),
                        loop.refused, events)


def _command_values(c: AttitudeThrustCommand) -> tuple[float, float, float, float]:
    return (c.roll_rad, c.pitch_rad, c.yaw_rad, c.thrust_n)


def describe(report: ReplayReport, metrics=None) -> str:
    """The report as text: the differences per channel, the open-loop note."""
    lines = [f'replayed {report.bag} (recorded with {report.recorded_controller or "?"}) '
             f'through {report.controller}: replay bag {report.out}']
    for title, comparison in (('command/attitude_thrust', report.attitude_thrust),
                              ('command/motor_speed', report.motor_speed)):
        lines.append(f'\n{title}: {comparison.matched} stamps on both sides, '
                     f'{comparison.only_recorded} only recorded, {comparison.only_replayed} '
                     f'only replayed' + ('; identical bit for bit' if comparison.identical else ''))
        lines.append(f'  {"channel":<8} {"RMS diff":>12} {"max |diff|":>12}')
        for c in comparison.channels:
            lines.append(f'  {c.name:<8} {c.rms:>12.6g} {c.max_abs:>12.6g}')
    if report.refused_inputs:
        lines.append(f'\n{report.refused_inputs} inputs refused (as the nodes would)')
    counts: dict[str, int] = {}
    for message in report.events:
        counts[message] = counts.get(message, 0) + 1
    for message, n in counts.items():
        lines.append(f'loop: {message}' + (f' ({n} times)' if n > 1 else ''))
    if metrics is not None:
        lines.append(f'\nmetrics of the replay bag: ISE {metrics.ise:.4f} m^2 s (the recorded '
                     f'flight), ISCI {metrics.isci:.1f} N^2 s (the replayed thrust)')
    lines.append(OPEN_LOOP_NOTE)
    return '\n'.join(lines)


def report_json(report: ReplayReport, metrics=None) -> str:
    out = report.as_dict()
    if metrics is not None:
        out['metrics'] = metrics.as_dict()
    return json.dumps(out)
