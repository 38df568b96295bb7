"""fmfc_ros.messages.cdr against the path it replaces: wire.py messages through rclpy.serialization.

Encoders: the bytes must be those ``publish(wire.<x>_message(...))`` sends. rclpy
leaves alignment padding uninitialised, and ``serialize_message`` sizes its buffer by
rmw_fastrtps' estimate (a JointState comes out 4-8 bytes longer than on the wire), so
the comparison goes through an independent reference writer here, which walks any
message by its rosidl introspection: its bytes must equal serialize_message's at every
byte rclpy writes a value to, its estimate must be serialize_message's length, and its
bytes (zero padding, the wire's length) must equal the encoder's exactly. The wire's
length itself is checked over DDS (``test_encoders_give_the_length_publish_sends``).

Decoders: on any bytes, the outcome (value, compared by float bits; or the
MessageError's text) must be that of ``wire.<x>(deserialize_message(data, T))``; bytes
rclpy refuses must raise MessageError. Bytes come from rclpy, from the reference writer
in both endiannesses with non-zero padding, truncated, mutated, or random.

Hypothesis runs derandomised, so CI sees the same examples every time.
"""
from __future__ import annotations

import math
import os
import struct
import sys
import tempfile
from dataclasses import fields, is_dataclass

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist, Vector3Stamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from rosidl_parser.definition import (AbstractString, Array, BasicType, NamespacedType,
                                      UnboundedSequence)
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from fmfc_ros.messages import cdr, wire
from fmfc_ros.model.samples import (NS_PER_S, AttitudeThrustCommand, MotorSpeedCommand,
                              OdometrySample, ReferenceSample)
from fmfc_ros.messages.wire import MessageError


def _settings(examples: int) -> settings:
    return settings(derandomize=True, deadline=None, max_examples=examples,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# -- the reference writer ------------------------------------------------------------------
_PRIMITIVE = {'double': 'd', 'float': 'f', 'int8': 'b', 'uint8': 'B', 'octet': 'B',
              'char': 'B', 'boolean': '?', 'int16': 'h', 'uint16': 'H', 'int32': 'i',
              'uint32': 'I', 'int64': 'q', 'uint64': 'Q'}


class ReferenceWriter:
    """Plain CDR of any message, written from the spec (test oracle, kept simple).

    ``mask`` marks the bytes that carry a value (1) against padding (0). ``estimate``
    follows rmw_fastrtps' size estimate, which serialize_message uses as its length (it
    aligns before a sequence of primitives even when the sequence is empty); the wire
    carries ``offset`` bytes of payload.
    """

    def __init__(self, endian: str = '<', pad: int = 0):
        self.endian, self.pad = endian, pad
        self.buf = bytearray(b'\x00\x01\x00\x00' if endian == '<' else b'\x00\x00\x00\x00')
        self.mask = bytearray(b'\x01' * 4)
        self.estimate = 0

    @property
    def offset(self) -> int:
        return len(self.buf) - 4

    def align(self, size: int) -> None:
        while self.offset % size:
            self.buf.append(self.pad)
            self.mask.append(0)
        self.estimate += -self.estimate % size

    def raw(self, data: bytes) -> None:
        self.buf += data
        self.mask += b'\x01' * len(data)
        self.estimate += len(data)

    def primitive(self, typename: str, value) -> None:
        fmt = _PRIMITIVE[typename]
        self.align(struct.calcsize(fmt))
        self.raw(struct.pack(self.endian + fmt, value))

    def string(self, value) -> None:
        """str as rclpy sends it (cut at the first NUL); bytes as they are given."""
        data = value if isinstance(value, bytes) else value.encode().split(b'\0')[0] + b'\0'
        self.primitive('uint32', len(data))
        self.raw(data)

    def value(self, typ, value) -> None:
        if isinstance(typ, BasicType):
            self.primitive(typ.typename, value)
        elif isinstance(typ, AbstractString):
            self.string(value)
        elif isinstance(typ, NamespacedType):
            for name, slot in zip(type(value).get_fields_and_field_types(), value.SLOT_TYPES):
                self.value(slot, getattr(value, name))
        elif isinstance(typ, Array):
            for item in value:
                self.value(typ.value_type, item)
        elif isinstance(typ, UnboundedSequence):
            self.primitive('uint32', len(value))
            if not len(value) and isinstance(typ.value_type, BasicType):
                size = struct.calcsize(_PRIMITIVE[typ.value_type.typename])
                self.estimate += -self.estimate % size
            for item in value:
                self.value(typ.value_type, item)
        else:
            raise NotImplementedError(typ)

    def message(self, msg) -> 'ReferenceWriter':
        self.value(NamespacedType(['x', 'msg'], type(msg).__name__), msg)
        return self

    def bytes(self) -> tuple[bytes, bytes]:
        """The message as it goes on the wire, and its value mask."""
        return bytes(self.buf), bytes(self.mask)

    def estimated_length(self) -> int:
        """The length serialize_message gives (encapsulation + estimate)."""
        return 4 + max(self.estimate, self.offset)


def reference(msg, endian: str = '<', pad: int = 0) -> bytes:
    return ReferenceWriter(endian, pad).message(msg).bytes()[0]


def assert_encodes_like_rclpy(encoded: bytes, msg) -> None:
    ser = serialize_message(msg)
    writer = ReferenceWriter().message(msg)
    ref, mask = writer.bytes()
    assert len(ser) == writer.estimated_length(), \
        'the reference writer has not got serialize_message\'s length'
    differ = [i for i, (a, b, m) in enumerate(zip(ser, ref, mask)) if m and a != b]
    assert not differ, f'the reference writer differs from rclpy at bytes {differ[:8]}'
    assert isinstance(encoded, bytes)
    if encoded != ref:
        first = next((i for i, (a, b) in enumerate(zip(encoded, ref)) if a != b),
                     min(len(encoded), len(ref)))
        pytest.fail(f'encoded {len(encoded)} bytes, rclpy {len(ref)}; first difference at '
                    f'byte {first}: {encoded[first:first + 8].hex()} != '
                    f'{ref[first:first + 8].hex()}')


# -- comparing outcomes bit for bit ------------------------------------------------------
def bits(value):
    """A value with every float replaced by its 8 bytes (NaN payloads and -0.0 count)."""
    if isinstance(value, float):
        assert type(value) is float, f'{type(value)} is not a Python float'
        return struct.pack('<d', value)
    if is_dataclass(value):
        return (type(value).__name__,) + tuple((f.name, bits(getattr(value, f.name)))
                                               for f in fields(value))
    if isinstance(value, (tuple, list)):
        return (type(value).__name__,) + tuple(bits(v) for v in value)
    assert isinstance(value, int)
    return value


MALFORMED = ('malformed',)


class _StderrTap:
    """What C code writes to fd 2 during a call (rclpy's typesupport reports some faults
    there only)."""

    def __init__(self):
        self._file = tempfile.TemporaryFile()

    def call(self, fn, *args):
        sys.stderr.flush()
        self._file.seek(0)
        self._file.truncate()
        saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        try:
            return fn(*args)
        finally:
            os.dup2(saved, 2)
            os.close(saved)

    def text(self) -> bytes:
        self._file.seek(0)
        return self._file.read()


_TAP = _StderrTap()
# A sequence count beyond the end of the bytes inside a nested message (a trajectory
# point's transforms): rclpy's typesupport prints this, leaves the sequence empty and
# returns the message as if it were whole (measured with Jazzy's wheels). Those bytes
# are truncated; the decoders refuse them as rclpy meant to.
_RCLPY_TRUNCATION = b'sequence size exceeds remaining buffer'


def rclpy_outcome(convert, msg_type, data: bytes):
    try:
        msg = _TAP.call(deserialize_message, data, msg_type)
    except Exception:       # noqa: BLE001 - rclpy's RMWError and friends
        return MALFORMED
    if _RCLPY_TRUNCATION in _TAP.text():
        return MALFORMED
    try:
        return ('ok', bits(convert(msg)))
    except MessageError as error:
        return ('error', str(error))


def cdr_outcome(decode, data):
    try:
        return ('ok', bits(decode(data)))
    except MessageError as error:
        return ('error', str(error))


def assert_decodes_like_rclpy(decode, convert, msg_type, data: bytes) -> None:
    got = cdr_outcome(decode, data)
    if bytes(data[:2]) not in (b'\x00\x00', b'\x00\x01'):
        assert got[0] == 'error', 'only plain CDR (00 00, 00 01) is accepted'
        return
    expected = rclpy_outcome(convert, msg_type, data)
    if expected == MALFORMED:
        assert got[0] == 'error', f'rclpy refuses these bytes, cdr gave {got}'
    else:
        assert got == expected


# -- strategies --------------------------------------------------------------------------
def float_from_bits(b: int) -> float:
    return struct.unpack('<d', struct.pack('<Q', b))[0]


SIGNALLING_NAN = float_from_bits(0x7ff0000000000001)
floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(0, 2**64 - 1).map(float_from_bits),     # NaN payloads, sNaN, subnormals
    st.sampled_from([0.0, -0.0, math.inf, -math.inf, math.nan, -math.nan, SIGNALLING_NAN,
                     1.7976931348623157e308, -1e308, 5e-324, -5e-324, 2.2250738585072014e-308]),
    st.floats(-10.0, 10.0))
MAX_STAMP = (2**31 - 1) * NS_PER_S + NS_PER_S - 1
stamps = st.one_of(st.integers(0, MAX_STAMP),
                   st.sampled_from([0, 1, NS_PER_S - 1, NS_PER_S, MAX_STAMP - NS_PER_S + 1,
                                    MAX_STAMP]))
texts = st.one_of(st.text(max_size=24),
                  st.sampled_from(['', 'world', 'base_link', 'hummingbird/base_link', 'ü',
                                   '機体/base', 'a\x00b', '\x00', 'x' * 31]))
vec3 = st.tuples(floats, floats, floats)
quat = st.tuples(floats, floats, floats, floats)
odometry_samples = st.builds(OdometrySample, stamps, vec3, quat, vec3, vec3)
reference_samples = st.builds(ReferenceSample, stamps, vec3, quat, vec3, vec3, vec3, vec3)
attitude_commands = st.builds(AttitudeThrustCommand, stamps, floats, floats, floats, floats)
motor_commands = st.builds(MotorSpeedCommand, stamps, st.tuples(floats, floats, floats, floats))
sec32 = st.integers(-2**31, 2**31 - 1)
nanosec32 = st.one_of(st.integers(0, NS_PER_S - 1), st.integers(0, 2**32 - 1))


def set_stamp(header, sec: int, nanosec: int) -> None:
    header.stamp = Time(sec=sec, nanosec=nanosec)


# -- encoders ----------------------------------------------------------------------------
@_settings(300)
@given(odometry_samples, texts)
def test_encode_odometry_is_rclpys_bytes(sample, child):
    msg = wire.odometry_message(sample, child)
    assert_encodes_like_rclpy(cdr.encode_odometry(sample, child), msg)
    assert_encodes_like_rclpy(cdr.OdometryEncoder(child).encode(sample), msg)


@_settings(200)
@given(stamps)
def test_encode_clock_is_rclpys_bytes(stamp):
    assert_encodes_like_rclpy(cdr.encode_clock(stamp), wire.clock_message(stamp))


@_settings(300)
@given(motor_commands)
def test_encode_motor_speed_is_rclpys_bytes(cmd):
    assert_encodes_like_rclpy(cdr.encode_motor_speed(cmd), wire.motor_speed_message(cmd))


@_settings(300)
@given(attitude_commands)
def test_encode_attitude_thrust_is_rclpys_bytes(cmd):
    assert_encodes_like_rclpy(cdr.encode_attitude_thrust(cmd), wire.attitude_thrust_message(cmd))


state_values = st.one_of(floats, st.integers(-2**60, 2**60),
                         st.floats(width=32).map(np.float32), floats.map(np.float64))


@st.composite
def states(draw):
    names = draw(st.lists(st.one_of(texts, st.sampled_from(['kp', 'ki', 'e_z'])), max_size=9))
    keys = st.one_of(st.sampled_from(names), texts) if names else texts
    return names, draw(st.dictionaries(keys, state_values, max_size=10))


@_settings(300)
@given(stamps, states())
def test_encode_state_is_rclpys_bytes(stamp, state):
    names, values = state
    msg = wire.state_message(stamp, names, values)
    assert_encodes_like_rclpy(cdr.encode_state(stamp, names, values), msg)
    assert_encodes_like_rclpy(cdr.StateEncoder(names).encode(stamp, values), msg)


@st.composite
def trajectories(draw):
    """Samples whose offsets from the first fit a Duration (int32 seconds)."""
    first = draw(reference_samples)
    rest = draw(st.lists(reference_samples, max_size=5))
    if draw(st.booleans()):     # the usual case: increasing stamps close together
        rest = [type(s)(first.stamp_ns + k * 10_000_000, *[getattr(s, f.name) for f in
                                                           fields(s)][1:])
                for k, s in enumerate(rest, 1)]
    return [first] + rest


@_settings(250)
@given(trajectories())
def test_encode_trajectory_is_rclpys_bytes(samples):
    assert_encodes_like_rclpy(cdr.encode_trajectory(samples), wire.trajectory_message(samples))


@_settings(60)
@given(trajectories(), texts, texts)
def test_encode_trajectory_with_other_frame_and_joint(samples, frame, joint):
    msg = wire.trajectory_message(samples, frame, joint)
    assert_encodes_like_rclpy(cdr.encode_trajectory(samples, frame, joint), msg)
    assert_encodes_like_rclpy(cdr.TrajectoryEncoder(frame, joint).encode(samples), msg)


@_settings(200)
@given(stamps, st.one_of(vec3, st.tuples(st.integers(-99, 99), floats, floats),
                         vec3.map(np.array)))
def test_encode_wind_is_rclpys_bytes(stamp, air):
    assert_encodes_like_rclpy(cdr.encode_wind(stamp, air), wire.wind_message(stamp, air))


def test_encoders_refuse_stamps_outside_int32_seconds():
    late = 2**31 * NS_PER_S
    zero = (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='stamp'):
        cdr.encode_clock(late)
    with pytest.raises(ValueError, match='stamp'):
        cdr.encode_odometry(OdometrySample(late, zero, (1.0, 0.0, 0.0, 0.0), zero, zero), 'b')
    with pytest.raises(ValueError, match='stamp'):
        cdr.encode_motor_speed(MotorSpeedCommand(-late - NS_PER_S, (0.0,) * 4))
    with pytest.raises(ValueError, match='time_from_start'):
        ref = ReferenceSample(0, zero, (1.0, 0.0, 0.0, 0.0), zero, zero, zero, zero)
        cdr.encode_trajectory([ref, ReferenceSample(late, *[getattr(ref, f.name) for f in
                                                            fields(ref)][1:])])
    with pytest.raises(ValueError, match='at least one'):
        cdr.encode_trajectory([])
    with pytest.raises(ValueError, match='cannot encode'):
        cdr.encode_motor_speed(MotorSpeedCommand(0, (0.0, 0.0, 'fast', 0.0)))


@pytest.mark.parametrize('rotor_count', [4, 6, 8])
def test_motor_speed_has_one_named_entry_per_rotor_and_a_receiver_refuses_another_count(rotor_count):
    cmd = MotorSpeedCommand(7, tuple(100.0 + i for i in range(rotor_count)))
    assert_encodes_like_rclpy(cdr.encode_motor_speed(cmd), wire.motor_speed_message(cmd))
    assert list(wire.motor_speed_message(cmd).name) == [f'rotor_{i}' for i in range(rotor_count)]
    assert cdr.decode_motor_speed(cdr.encode_motor_speed(cmd), rotor_count) == cmd
    for other in (rotor_count - 2, rotor_count + 2):
        with pytest.raises(MessageError, match=f"rotor_{rotor_count - 1}"):
            cdr.decode_motor_speed(cdr.encode_motor_speed(cmd), other)
        with pytest.raises(MessageError):
            wire.motor_speed_command(wire.motor_speed_message(cmd), other)


# -- decoders ----------------------------------------------------------------------------
def decoded_variants(msg):
    """rclpy's bytes (garbage padding), with trailing junk, and the reference writer's in
    both byte orders with non-zero padding."""
    ser = serialize_message(msg)
    return [ser, ser + b'trailing', reference(msg, '<', 0xA5), reference(msg, '>', 0x5A)]


@st.composite
def odometry_messages(draw):
    msg = Odometry()
    set_stamp(msg.header, draw(sec32), draw(nanosec32))
    msg.header.frame_id = draw(texts)
    msg.child_frame_id = draw(texts)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = draw(vec3)
    q.x, q.y, q.z, q.w = draw(quat)
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    v.x, v.y, v.z = draw(vec3)
    w.x, w.y, w.z = draw(vec3)
    covariances = st.one_of(st.just([0.0] * 36), st.lists(floats, min_size=36, max_size=36))
    msg.pose.covariance = draw(covariances)
    msg.twist.covariance = draw(covariances)
    return msg


@_settings(300)
@given(odometry_messages())
def test_decode_odometry_is_wires_sample(msg):
    expected = bits(wire.odometry_sample(msg))
    for data in decoded_variants(msg):
        assert bits(cdr.decode_odometry(data)) == expected
        assert_decodes_like_rclpy(cdr.decode_odometry, wire.odometry_sample, Odometry, data)
    assert bits(cdr.decode_odometry(memoryview(serialize_message(msg)))) == expected


@_settings(200)
@given(odometry_samples, texts)
def test_decode_odometry_reads_encode_odometry(sample, child):
    assert bits(cdr.decode_odometry(cdr.encode_odometry(sample, child))) == bits(sample)


@_settings(200)
@given(sec32, nanosec32)
def test_decode_clock(sec, nanosec):
    msg = Clock(clock=Time(sec=sec, nanosec=nanosec))
    for data in decoded_variants(msg):
        assert cdr.decode_clock(data) == wire.from_time(msg.clock)
        assert_decodes_like_rclpy(cdr.decode_clock, lambda m: wire.from_time(m.clock), Clock,
                                  data)


def test_decode_header_stamp_is_wires():
    assert cdr.decode_header_stamp is wire.cdr_header_stamp_ns
    msg = Vector3Stamped()
    set_stamp(msg.header, 12, 345)
    assert cdr.decode_header_stamp(reference(msg, '>', 0xFF)) == 12 * NS_PER_S + 345


def test_the_attitude_thrust_table_is_wires_names():
    assert tuple(e.joint for e in cdr.ATTITUDE_THRUST_ENTRIES) == wire.ATTITUDE_THRUST_NAMES
    assert [e.attribute for e in cdr.ATTITUDE_THRUST_ENTRIES] == [
        f.name for f in fields(AttitudeThrustCommand)][1:]


@st.composite
def _names_like(draw, names):
    """Mostly the right names; else near misses and anything."""
    names = list(names)
    wrong = st.one_of(
        st.permutations(names),
        st.sampled_from([names[:-1], names + ['extra'], names + [names[-1]],
                         [n.upper() for n in names], [names[0] + ' '] + names[1:],
                         names[:1] + [names[1] + '\x00x'] + names[2:]]),
        st.lists(st.one_of(st.sampled_from(names), texts), max_size=6))
    return names if draw(st.sampled_from([True] * 3 + [False])) else draw(wrong)


@st.composite
def joint_states(draw, names, field):
    msg = JointState()
    set_stamp(msg.header, draw(sec32), draw(nanosec32))
    msg.header.frame_id = draw(st.one_of(st.just(''), texts))
    msg.name = draw(_names_like(names))
    for array in ('position', 'velocity', 'effort'):
        if array == field:
            size = draw(st.sampled_from([len(names)] * 3 + [None]))
            values = (st.lists(floats, min_size=size, max_size=size) if size is not None
                      else st.lists(floats, max_size=7))
        else:
            values = st.one_of(st.just([]), st.just([]), st.lists(floats, max_size=5))
        setattr(msg, array, draw(values))
    return msg


JOINT_STATE_CODECS = {
    'attitude_thrust': (cdr.decode_attitude_thrust, wire.attitude_thrust_command,
                        wire.ATTITUDE_THRUST_NAMES, 'position'),
    'motor_speed': (cdr.decode_motor_speed, wire.motor_speed_command, wire.ROTOR_NAMES,
                    'velocity'),
}


@pytest.mark.parametrize('codec', JOINT_STATE_CODECS)
@_settings(300)
@given(data=st.data())
def test_decode_joint_state_is_wires_command_or_error(codec, data):
    decode, convert, names, field = JOINT_STATE_CODECS[codec]
    msg = data.draw(joint_states(names, field))
    if not any('\x00' in n for n in msg.name):      # rclpy cuts names at a NUL
        try:
            expected = ('ok', bits(convert(msg)))
        except MessageError as error:
            expected = ('error', str(error))
        assert cdr_outcome(decode, serialize_message(msg)) == expected
    for variant in decoded_variants(msg):
        assert_decodes_like_rclpy(decode, convert, JointState, variant)


@_settings(200)
@given(motor_commands, attitude_commands)
def test_decoders_read_the_encoders(motor, attitude):
    assert bits(cdr.decode_motor_speed(cdr.encode_motor_speed(motor))) == bits(motor)
    assert bits(cdr.decode_attitude_thrust(cdr.encode_attitude_thrust(attitude))) == bits(attitude)


@st.composite
def raw_joint_states(draw, names, field):
    """JointState bytes with names as raw strings: invalid UTF-8, NULs inside, no
    terminating NUL, length 0, and the right names written in such ways."""
    def raw_name(name):
        b = name.encode()
        return st.sampled_from([b + b'\0'] * 6 + [b, b + b'\0\0', b + b'\0junk', b'\0' + b, b''])
    w = ReferenceWriter(draw(st.sampled_from('<>')), draw(st.sampled_from([0, 0xA5])))
    w.primitive('int32', draw(sec32))
    w.primitive('uint32', draw(nanosec32))
    w.string(draw(st.one_of(st.binary(max_size=9), st.just(b'\0'))))
    like_names = st.tuples(*[raw_name(n) for n in names]).map(list)
    anything = st.lists(st.one_of(st.binary(max_size=9),
                                  st.sampled_from([b'\xff\xfe\0', b'r\xc3\0'])), max_size=5)
    raws = draw(like_names if draw(st.sampled_from([True] * 3 + [False])) else anything)
    w.primitive('uint32', len(raws))
    for raw in raws:
        w.string(raw)
    for array in ('position', 'velocity', 'effort'):
        right = array == field and draw(st.sampled_from([True] * 3 + [False]))
        n = len(names) if right else draw(st.sampled_from([0, 0, 0, 1, 4, 5]))
        w.primitive('uint32', n)
        for v in draw(st.lists(floats, min_size=n, max_size=n)):
            w.primitive('double', v)
    return w.bytes()[0]


@pytest.mark.parametrize('codec', JOINT_STATE_CODECS)
@_settings(300)
@given(data=st.data())
def test_decode_joint_state_names_as_rclpy_reads_them(codec, data):
    decode, convert, names, field = JOINT_STATE_CODECS[codec]
    assert_decodes_like_rclpy(decode, convert, JointState,
                              data.draw(raw_joint_states(names, field)))


# -- trajectories ------------------------------------------------------------------------
RECEIVE_NS = 7 * NS_PER_S + 123      # "now" for a zero-stamped trajectory with offsets


def decode_trajectory(data):
    return cdr.decode_trajectory(data, RECEIVE_NS)


def trajectory_samples(msg):
    return wire.reference_samples(msg, RECEIVE_NS)


@st.composite
def raw_trajectories(draw):
    """Any shape the message can take: 0-3 points, each with 0-2 transforms, velocities
    and accelerations, any time_from_start (negative seconds too), any header stamp
    (zero included: "now"), any joint names."""
    msg = MultiDOFJointTrajectory()
    set_stamp(msg.header, draw(st.one_of(st.just(0), sec32)), draw(st.one_of(st.just(0), nanosec32)))
    msg.header.frame_id = draw(texts)
    msg.joint_names = draw(st.lists(texts, max_size=2))
    for _ in range(draw(st.integers(0, 3))):
        point = MultiDOFJointTrajectoryPoint()
        for _ in range(draw(st.integers(0, 2))):
            t = Transform()
            t.translation.x, t.translation.y, t.translation.z = draw(vec3)
            t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = draw(quat)
            point.transforms.append(t)
        for seq in (point.velocities, point.accelerations):
            for _ in range(draw(st.integers(0, 2))):
                tw = Twist()
                tw.linear.x, tw.linear.y, tw.linear.z = draw(vec3)
                tw.angular.x, tw.angular.y, tw.angular.z = draw(vec3)
                seq.append(tw)
        point.time_from_start.sec = draw(st.one_of(st.integers(-2, 3), sec32))
        point.time_from_start.nanosec = draw(st.one_of(st.sampled_from([0, 10_000_000]), nanosec32))
        msg.points.append(point)
    return msg


@_settings(300)
@given(raw_trajectories())
def test_decode_trajectory_is_wires_samples_or_error(msg):
    for data in decoded_variants(msg):
        assert_decodes_like_rclpy(decode_trajectory, trajectory_samples,
                                  MultiDOFJointTrajectory, data)


@_settings(150)
@given(trajectories())
def test_decode_trajectory_reads_encode_trajectory(samples):
    # Samples out of order come back as the same refusal as through rclpy.
    assert_decodes_like_rclpy(decode_trajectory, trajectory_samples, MultiDOFJointTrajectory,
                              cdr.encode_trajectory(samples))


# -- malformed bytes ---------------------------------------------------------------------
DECODERS = {
    'odometry': (cdr.decode_odometry, wire.odometry_sample, Odometry),
    'clock': (cdr.decode_clock, lambda m: wire.from_time(m.clock), Clock),
    'attitude_thrust': (cdr.decode_attitude_thrust, wire.attitude_thrust_command, JointState),
    'motor_speed': (cdr.decode_motor_speed, wire.motor_speed_command, JointState),
    'trajectory': (decode_trajectory, trajectory_samples, MultiDOFJointTrajectory),
}


def _examples():
    zero = (0.0, 0.0, 0.0)
    odom = wire.odometry_message(OdometrySample(5, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0),
                                                zero, zero), 'hummingbird/base_link')
    return {
        'odometry': odom,
        'clock': wire.clock_message(5 * NS_PER_S + 7),
        'attitude_thrust': wire.attitude_thrust_message(AttitudeThrustCommand(5, 0.1, 0.2,
                                                                              0.3, 9.0)),
        'motor_speed': wire.motor_speed_message(MotorSpeedCommand(5, (1.0, 2.0, 3.0, 4.0))),
        'trajectory': wire.trajectory_message([
            ReferenceSample(5 * NS_PER_S, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), zero, zero,
                            zero, zero),
            ReferenceSample(5 * NS_PER_S + 10_000_000, (1.5, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0),
                            (0.1, 0.0, 0.0), zero, zero, zero)]),
    }


EXAMPLES = _examples()


@pytest.mark.parametrize('kind', DECODERS)
def test_every_truncation_is_refused_as_rclpy_refuses_it(kind):
    decode, convert, msg_type = DECODERS[kind]
    for data in decoded_variants(EXAMPLES[kind]):
        for end in range(len(data)):
            assert_decodes_like_rclpy(decode, convert, msg_type, data[:end])
        with pytest.raises(MessageError):
            decode(data[:len(data) // 2])


@pytest.mark.parametrize('kind', DECODERS)
def test_malformed_messages_name_the_fault(kind):
    decode = DECODERS[kind][0]
    with pytest.raises(MessageError, match='not a plain CDR message'):
        decode(b'')
    with pytest.raises(MessageError, match='not a plain CDR message'):
        decode(b'\x00\x07' + serialize_message(EXAMPLES[kind])[2:])     # XCDR2
    with pytest.raises(MessageError, match='truncated at'):
        decode(b'\x00\x01\x00\x00\x01')
    if kind != 'clock':
        with pytest.raises(MessageError, match=r'truncated at header\.frame_id'):
            decode(b'\x00\x01\x00\x00' + bytes(8) + struct.pack('<I', 10**9) + b'world\0')


@pytest.mark.parametrize('kind', DECODERS)
@_settings(300)
@given(data=st.data())
def test_mutated_and_random_bytes_decode_as_rclpy_decodes_them(kind, data):
    decode, convert, msg_type = DECODERS[kind]
    if data.draw(st.booleans()):
        raw = bytearray(data.draw(st.sampled_from(decoded_variants(EXAMPLES[kind]))))
        for _ in range(data.draw(st.integers(1, 3))):
            at = data.draw(st.integers(0, len(raw) - 1))
            raw[at] = data.draw(st.one_of(st.integers(0, 255), st.sampled_from([0, 1, 0xFF])))
        if data.draw(st.booleans()):
            raw = raw[:data.draw(st.integers(0, len(raw)))]
    else:
        head = data.draw(st.sampled_from([b'', b'\x00\x01\x00\x00', b'\x00\x00\x00\x00']))
        raw = head + data.draw(st.binary(max_size=160))
    assert_decodes_like_rclpy(decode, convert, msg_type, bytes(raw))


# -- the optional yaw-rate entry of the attitude-thrust table -----------------------------------
def test_attitude_thrust_carries_a_yaw_rate_and_accepts_commands_without_one():
    cmd = AttitudeThrustCommand(7, 0.1, -0.2, 0.3, 12.0, -0.5)
    msg = deserialize_message(cdr.encode_attitude_thrust(cmd), JointState)
    assert list(msg.name) == ['roll', 'pitch', 'yaw', 'thrust', 'yaw_rate']
    assert list(msg.position) == [0.1, -0.2, 0.3, 12.0, -0.5]
    assert cdr.decode_attitude_thrust(cdr.encode_attitude_thrust(cmd)) == cmd
    # Another node's position controller, without a yaw rate: 0.
    msg.name, msg.position = ['roll', 'pitch', 'yaw', 'thrust'], [0.1, -0.2, 0.3, 12.0]
    data = serialize_message(msg)
    assert cdr.decode_attitude_thrust(data) == wire.attitude_thrust_command(msg) == \
        AttitudeThrustCommand(7, 0.1, -0.2, 0.3, 12.0, 0.0)
    msg.name = ['roll', 'pitch', 'yaw', 'yaw_rate']
    with pytest.raises(MessageError, match=r"names \['roll', 'pitch', 'yaw', 'yaw_rate'\] are "
                                           r"not \['roll', 'pitch', 'yaw', 'thrust', 'yaw_rate'\]"):
        cdr.decode_attitude_thrust(serialize_message(msg))
    msg.name = list(wire.ATTITUDE_THRUST_NAMES)
    with pytest.raises(MessageError, match='position has 4 values, expected 5'):
        cdr.decode_attitude_thrust(serialize_message(msg))


def test_the_trajectory_header_and_points_as_wire_sends_them():
    """A readable spot check next to the generated ones: the decoded message."""
    zero = (0.0, 0.0, 0.0)
    samples = [ReferenceSample(NS_PER_S + k * 10**8, (float(k), 0.0, 1.0), (1.0, 0.0, 0.0, 0.0),
                               (0.5, 0.0, 0.0), zero, zero, zero) for k in range(3)]
    msg = deserialize_message(cdr.encode_trajectory(samples), MultiDOFJointTrajectory)
    assert (msg.header.stamp.sec, msg.header.frame_id, list(msg.joint_names)) == (
        1, 'world', ['base_link'])
    assert [p.time_from_start.nanosec for p in msg.points] == [0, 10**8, 2 * 10**8]
    assert [p.transforms[0].translation.x for p in msg.points] == [0.0, 1.0, 2.0]
    assert wire.reference_samples(msg, 0) == samples


# -- the wire's length -------------------------------------------------------------------
@pytest.mark.dds
def test_encoders_give_the_length_publish_sends(ros_domain):
    """What ``publish(msg)`` puts on the wire (taken by a raw subscription) has the
    encoder's length and its bytes at every byte that carries a value: the encoders'
    output is what any ROS 2 reader (a bag, rosbags' length check) expects."""
    from graph_helpers import Probe
    zero = (0.0, 0.0, 0.0)
    ref = ReferenceSample(1_500_000_000, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), zero,
                          zero, zero, zero)
    cases = {
        'odometry': (Odometry, wire.odometry_message(
            OdometrySample(7, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), zero, zero), 'base'),
            cdr.encode_odometry(OdometrySample(7, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0),
                                               zero, zero), 'base')),
        'clock': (Clock, wire.clock_message(12), cdr.encode_clock(12)),
        'motor_speed': (JointState, wire.motor_speed_message(MotorSpeedCommand(
            5, (1.0, 2.0, 3.0, 4.0))), cdr.encode_motor_speed(MotorSpeedCommand(
                5, (1.0, 2.0, 3.0, 4.0)))),
        'attitude_thrust': (JointState, wire.attitude_thrust_message(
            AttitudeThrustCommand(5, 0.1, 0.2, 0.3, 9.0)),
            cdr.encode_attitude_thrust(AttitudeThrustCommand(5, 0.1, 0.2, 0.3, 9.0))),
        'state': (JointState, wire.state_message(5, ['kp', 'e_z', 'x'], {'kp': 1.0}),
                  cdr.encode_state(5, ['kp', 'e_z', 'x'], {'kp': 1.0})),
        'trajectory': (MultiDOFJointTrajectory, wire.trajectory_message([ref]),
                       cdr.encode_trajectory([ref])),
        'wind': (Vector3Stamped, wire.wind_message(5, zero), cdr.encode_wind(5, zero)),
    }
    probe = Probe('cdr_wire_length')
    try:
        received = {name: [] for name in cases}
        publishers = {}
        for name, (msg_type, _msg, _encoded) in cases.items():
            probe.node.create_subscription(msg_type, f'wire/{name}', received[name].append,
                                           10, raw=True)
            publishers[name] = probe.node.create_publisher(msg_type, f'wire/{name}', 10)
        assert probe.spin_until(lambda: all(p.get_subscription_count() for p in
                                            publishers.values()), 20.0)
        for name, (_type, msg, _encoded) in cases.items():
            publishers[name].publish(msg)
        assert probe.spin_until(lambda: all(received.values()), 20.0), \
            f'nothing received on {[n for n, r in received.items() if not r]}'
        for name, (_type, msg, encoded) in cases.items():
            on_wire = bytes(received[name][0])
            _ref, mask = ReferenceWriter().message(msg).bytes()
            assert len(on_wire) == len(encoded), \
                f'{name}: the wire has {len(on_wire)} bytes, the encoder {len(encoded)}'
            assert all(a == b for a, b, m in zip(on_wire, encoded, mask) if m), name
    finally:
        probe.close()
