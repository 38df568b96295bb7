"""The core samples straight to and from CDR bytes, without rclpy message objects.

The nodes' hot path used to build rclpy messages (``fmfc_ros.messages.wire``) and have rclpy
serialise them; here each message is one ``struct.Struct`` call over a layout computed
once per publisher (constant strings such as frame ids and joint names are packed into
the layout in advance), and decoding reads only the fields the nodes use.

Wire format (OMG CDR as written by ROS 2 Jazzy's rmw_fastrtps, "XCDR1" plain CDR):

* a 4-byte encapsulation header: ``00 01 00 00`` little endian (the encoders write
  this), ``00 00 00 00`` big endian (the decoders read both; bytes 2-3 are options and
  are ignored; any other encapsulation is refused);
* then the payload. Every primitive is aligned to its own size (int32/uint32 to 4,
  float64 to 8) *relative to the first payload byte*, i.e. absolute offset 4;
* ``string``: uint32 length counting the terminating NUL, the UTF-8 bytes, NUL;
* ``T[]`` (sequence): uint32 element count, then the elements; an empty sequence of
  float64 is not followed by alignment padding;
* ``T[N]`` (array): the N elements, no count;
* ``builtin_interfaces/Time`` and ``Duration``: int32 sec, uint32 nanosec.

Units are the samples' (``fmfc_ros.model.samples``): stamps in integer nanoseconds
(``sec * 1e9 + nanosec``), lengths m, angles rad, velocities m/s and rad/s, thrust N.

What "byte for byte" means here. The encoders give the bytes ``publish(msg)`` puts on
the wire, with zeros in every padding byte (rclpy leaves padding uninitialised: it holds
whatever the buffer held before). ``serialize_message`` agrees with them at every byte
that carries a value, but sizes its buffer by rmw_fastrtps' size *estimate*, which
counts 8-byte alignment before every float64 sequence even when the sequence is empty:
a JointState comes out of it 4 or 8 bytes longer than on the wire. The wire's length is
the one that counts: a reader that checks it (rosbags) refuses the longer one.

Like rclpy, a string is cut at its first NUL (rclpy hands C a NUL-terminated copy),
and decoded strings (only JointState names are decoded, for their check) become text as
rclpy makes it: the bytes up to the first NUL, UTF-8 with U+FFFD for invalid bytes.

Decoders raise ``wire.MessageError`` naming what is wrong for bytes that are not a
well-formed message of the type, and the same ``MessageError`` (same text) as the
``wire`` conversion for a well-formed message of the wrong shape. Bytes after the end
of the message are ignored, as rclpy ignores them.
"""
from __future__ import annotations

import struct
from dataclasses import fields
from functools import lru_cache
from itertools import repeat
from operator import attrgetter
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Sequence

from fmfc_ros.messages import wire
from fmfc_ros.model.samples import (NS_PER_S, AttitudeThrustCommand, MotorSpeedCommand,
                              OdometrySample, ReferenceSample)
from fmfc_ros.messages.wire import WORLD_FRAME, MessageError, rotor_names

__all__ = [
    'ATTITUDE_THRUST_ENTRIES', 'JointEntry', 'JointStateDecoder', 'JointStateEncoder',
    'NamedCommandCodec', 'OdometryEncoder', 'StateEncoder', 'TrajectoryEncoder',
    'decode_attitude_thrust', 'decode_clock', 'decode_header_stamp', 'decode_motor_speed',
    'decode_odometry', 'decode_trajectory', 'encode_attitude_thrust', 'encode_clock', 'encode_motor_speed',
    'encode_odometry', 'encode_state', 'encode_trajectory', 'encode_wind',
]

ENCAPSULATION = {'<': b'\x00\x01\x00\x00', '>': b'\x00\x00\x00\x00'}
JOINT_STATE_ARRAYS = ('position', 'velocity', 'effort')
_INT32_RANGE = range(-2**31, 2**31)

# Indexed by the encapsulation's second byte: 0 big endian, 1 little endian.
_HEAD = (struct.Struct('>iII'), struct.Struct('<iII'))    # stamp sec, nanosec, frame_id length
_TIME = (struct.Struct('>iI'), struct.Struct('<iI'))
_UINT32 = (struct.Struct('>I'), struct.Struct('<I'))


def _cdr_string(text: str) -> bytes:
    """A CDR string's bytes after its length: UTF-8 up to the first NUL, then NUL."""
    if not isinstance(text, str):
        raise TypeError(f'a CDR string must be str, not {type(text).__name__}')
    return text.encode('utf-8').split(b'\0', 1)[0] + b'\0'


def _encode_error(what: str, stamp_ns, error: Exception, *durations_ns) -> ValueError:
    labelled = [('stamp', stamp_ns)] + [('time_from_start', d) for d in durations_ns]
    for label, value in labelled:
        try:
            sec = int(value) // NS_PER_S
        except (TypeError, ValueError):
            break
        if sec not in _INT32_RANGE:
            return ValueError(f'{what}: {label} {value} ns does not fit builtin_interfaces '
                              '(int32 seconds)')
    return ValueError(f'cannot encode {what}: {error}')


# -- layouts -----------------------------------------------------------------------------
class _Layout:
    """A message layout being laid out once: a struct format whose constant parts
    (encapsulation, strings, sequence counts) become ``s`` fields packed from
    precomputed blobs, and whose per-message values are plain struct fields.

    ``pos`` is the payload offset (the alignment origin).
    """

    def __init__(self, endian: str = '<'):
        self.endian = endian
        self._fmt: list[str] = []
        self._blob = bytearray(ENCAPSULATION[endian])
        self._consts: list[bytes] = []
        self.pos = 0

    def _zeros(self, count: int) -> None:
        if not count:
            return
        if self._blob:
            self._blob += bytes(count)
        else:
            self._fmt.append(f'{count}x')

    def _align(self, size: int) -> None:
        pad = -self.pos % size
        self.pos += pad
        self._zeros(pad)

    def _flush(self) -> None:
        if self._blob:
            self._fmt.append(f'{len(self._blob)}s')
            self._consts.append(bytes(self._blob))
            self._blob = bytearray()

    def const(self, data: bytes, align: int = 1) -> None:
        self._align(align)
        self._blob += data
        self.pos += len(data)

    def uint32_const(self, value: int) -> None:
        self.const(struct.pack(self.endian + 'I', value), 4)

    def string(self, text: str) -> None:
        raw = _cdr_string(text)
        self.uint32_const(len(raw))
        self.const(raw)

    def values(self, code: str, size: int, count: int = 1) -> None:
        """``count`` values of one primitive type, given per message."""
        if count:
            self._align(size)
            self._flush()
            self._fmt.append(f'{count}{code}')
            self.pos += size * count

    def zeros(self, size: int, count: int) -> None:
        """``count`` primitives of ``size`` bytes that are always zero (e.g. covariances)."""
        self._align(size)
        self._zeros(size * count)
        self.pos += size * count

    def time(self) -> None:
        self.values('i', 4)
        self.values('I', 4)

    def float64_sequence(self, count: int) -> None:
        self.uint32_const(count)
        if count:
            self.values('d', 8, count)

    def build(self) -> tuple[struct.Struct, tuple[bytes, ...]]:
        """The struct and its constant blobs, in the order of their ``s`` fields."""
        self._flush()
        return struct.Struct(self.endian + ''.join(self._fmt)), tuple(self._consts)


# -- reading: the general path -------------------------------------------------------------
class _Reader:
    """A bounds-checked walk through CDR bytes (the general, slower decoding path)."""

    __slots__ = ('data', 'what', 'pos', 'endian')

    def __init__(self, data, what: str):
        n = len(data)
        if n < 4 or data[0] != 0 or data[1] > 1:
            raise MessageError(
                f'{what}: not a plain CDR message ({n} bytes, encapsulation '
                f'{bytes(data[:2]).hex() or "none"}; expected 0001 little endian or 0000 big '
                'endian)')
        self.data, self.what, self.pos = data, what, 4
        self.endian = '<' if data[1] else '>'

    def need(self, size: int, field: str, pos: int | None = None) -> None:
        pos = self.pos if pos is None else pos
        left = len(self.data) - pos
        if size > left:
            raise MessageError(f'{self.what} is truncated at {field}: it needs {size} bytes at '
                               f'payload offset {pos - 4}, {max(left, 0)} are left')

    def take(self, size: int, align: int, field: str) -> int:
        pos = self.pos + (-(self.pos - 4) % align)
        self.need(size, field, pos)
        self.pos = pos + size
        return pos

    def unpack(self, fmt: str, size: int, align: int, field: str) -> tuple:
        at = self.take(size, align, field)
        return struct.unpack_from(self.endian + fmt, self.data, at)

    def uint32(self, field: str) -> int:
        return self.unpack('I', 4, 4, field)[0]

    def stamp_ns(self, field: str) -> int:
        sec, nanosec = self.unpack('iI', 8, 4, field)
        return sec * NS_PER_S + nanosec

    def string(self, field: str) -> str:
        length = self.uint32(f'{field} (length)')
        at = self.take(length, 1, field)
        return bytes(self.data[at:at + length]).split(b'\0', 1)[0].decode('utf-8', 'replace')

    def skip_string(self, field: str) -> None:
        self.take(self.uint32(f'{field} (length)'), 1, field)

    def float64s(self, count: int, field: str) -> tuple[float, ...]:
        if not count:
            return ()
        at = self.take(8 * count, 8, field)
        return struct.unpack_from(f'{self.endian}{count}d', self.data, at)


# -- clock and header stamps ---------------------------------------------------------------
def _clock_layout():
    lay = _Layout()
    lay.time()
    return lay.build()


_CLOCK, (_CLOCK_HEAD,) = _clock_layout()


def encode_clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock (12 bytes): encapsulation, int32 sec, uint32 nanosec."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    try:
        return _CLOCK.pack(_CLOCK_HEAD, sec, nanosec)
    except struct.error as error:
        raise _encode_error('Clock', stamp_ns, error) from error


def decode_clock(data) -> int:
    """The time (ns) of a serialised rosgraph_msgs/Clock."""
    if len(data) >= 12 and data[0] == 0 and data[1] <= 1:
        sec, nanosec = _TIME[data[1]].unpack_from(data, 4)
        return sec * NS_PER_S + nanosec
    return _Reader(data, 'Clock').stamp_ns('clock')


decode_header_stamp = wire.cdr_header_stamp_ns


# -- odometry ----------------------------------------------------------------------------
class OdometryEncoder:
    """nav_msgs/Odometry for one publisher (its child frame id), as wire.odometry_message.

    Layout: Header (stamp; frame_id, ``world``), child_frame_id, then, aligned to 8:
    pose.position x y z (m), pose.orientation x y z w, 36 zero covariances,
    twist.linear x y z (body frame, m/s), twist.angular x y z (body, rad/s), 36 zero
    covariances: 680 bytes of float64 after the strings.
    """

    __slots__ = ('child_frame_id', '_pack', '_head', '_strings')

    def __init__(self, child_frame_id: str, frame_id: str = WORLD_FRAME):
        lay = _Layout()
        lay.time()
        lay.string(frame_id)
        lay.string(child_frame_id)
        lay.values('d', 8, 7)
        lay.zeros(8, 36)
        lay.values('d', 8, 6)
        lay.zeros(8, 36)
        pack, (self._head, self._strings) = lay.build()
        self._pack = pack.pack
        self.child_frame_id = child_frame_id

    def encode(self, sample: OdometrySample) -> bytes:
        sec, nanosec = divmod(int(sample.stamp_ns), NS_PER_S)
        qw, qx, qy, qz = sample.orientation_wxyz
        try:
            return self._pack(self._head, sec, nanosec, self._strings, *sample.position_m,
                              qx, qy, qz, qw, *sample.linear_velocity_body_m_s,
                              *sample.angular_velocity_body_rad_s)
        except struct.error as error:
            raise _encode_error('Odometry', sample.stamp_ns, error) from error


@lru_cache(maxsize=64)
def _odometry_encoder(child_frame_id: str) -> OdometryEncoder:
    return OdometryEncoder(child_frame_id)


def encode_odometry(sample: OdometrySample, child_frame_id: str) -> bytes:
    """``serialize_message(wire.odometry_message(sample, child_frame_id))``; a publisher
    should hold an ``OdometryEncoder(child_frame_id)`` instead (this caches 64 of them)."""
    return _odometry_encoder(child_frame_id).encode(sample)


_ODOMETRY_VALUES = (struct.Struct('>7d288x6d'), struct.Struct('<7d288x6d'))
_ODOMETRY_FLOATS_SIZE = 680     # pose, covariance, twist, covariance


def decode_odometry(data) -> OdometrySample:
    """``wire.odometry_sample(deserialize_message(data, Odometry))`` from CDR bytes.

    Reads the header stamp, skips header.frame_id and child_frame_id (whatever they
    are), reads position, orientation (x y z w on the wire, w x y z in the sample),
    linear and angular twist, and skips both covariances.
    """
    n = len(data)
    if n >= 16 and data[0] == 0 and data[1] <= 1:
        le = data[1]
        sec, nanosec, frame_length = _HEAD[le].unpack_from(data, 4)
        child = (19 + frame_length) & ~3        # 4-aligned in the payload
        if child + 4 <= n:
            at = child + 4 + _UINT32[le].unpack_from(data, child)[0]
            at = ((at + 3) & ~7) + 4            # 8-aligned in the payload
            if at + _ODOMETRY_FLOATS_SIZE <= n:
                (x, y, z, qx, qy, qz, qw, vx, vy, vz,
                 wx, wy, wz) = _ODOMETRY_VALUES[le].unpack_from(data, at)
                return OdometrySample(sec * NS_PER_S + nanosec, (x, y, z), (qw, qx, qy, qz),
                                      (vx, vy, vz), (wx, wy, wz))
    return _decode_odometry_general(data)


def _decode_odometry_general(data) -> OdometrySample:
    r = _Reader(data, 'Odometry')
    stamp = r.stamp_ns('header.stamp')
    r.skip_string('header.frame_id')
    r.skip_string('child_frame_id')
    x, y, z, qx, qy, qz, qw = r.float64s(7, 'pose.pose')
    r.float64s(36, 'pose.covariance')
    vx, vy, vz, wx, wy, wz = r.float64s(6, 'twist.twist')
    r.float64s(36, 'twist.covariance')
    return OdometrySample(stamp, (x, y, z), (qw, qx, qy, qz), (vx, vy, vz), (wx, wy, wz))


# -- JointState --------------------------------------------------------------------------
class JointStateEncoder:
    """sensor_msgs/JointState with fixed names, header.frame_id and one float64 array.

    Layout: Header (stamp; frame_id), name (uint32 count, strings), then position,
    velocity, effort, each uint32 count + float64s; ``field`` holds one value per name,
    the other two are empty. The names part is packed once, here.
    """

    __slots__ = ('names', 'field', '_pack', '_head', '_names', '_rest')

    def __init__(self, names: Sequence[str], field: str = 'position', frame_id: str = ''):
        if field not in JOINT_STATE_ARRAYS:
            raise ValueError(f'{field!r} is not one of {JOINT_STATE_ARRAYS}')
        self.names, self.field = tuple(names), field
        lay = _Layout()
        lay.time()
        lay.string(frame_id)
        lay.uint32_const(len(self.names))
        for name in self.names:
            lay.string(name)
        for array in JOINT_STATE_ARRAYS:
            lay.float64_sequence(len(self.names) if array == field else 0)
        pack, consts = lay.build()
        self._pack = pack.pack
        self._head, self._names, self._rest = consts[0], consts[1], consts[2:]

    def encode(self, stamp_ns: int, values: Iterable[float]) -> bytes:
        """``values``: one per name, in the order of the names."""
        sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
        try:
            return self._pack(self._head, sec, nanosec, self._names, *values, *self._rest)
        except struct.error as error:
            raise _encode_error(f'JointState {self.field} of {list(self.names)}', stamp_ns,
                                error) from error


def _joint_block(names: Sequence[str], field: int, endian: str,
                 start: int) -> tuple[int, int, int, int]:
    """The part of a JointState from ``name`` to the end, starting at payload offset
    ``start`` (a multiple of 4) as the canonical message has it: (its size, a mask of
    the bytes that are fixed (counts, string lengths and bytes; not padding, not the
    values), those bytes, the offset of the values), the integers little-endian."""
    buf, fixed = bytearray(), bytearray()
    count = struct.Struct(endian + 'I').pack

    def put(data: bytes, is_fixed: bool = True) -> None:
        buf.extend(data)
        fixed.extend((b'\xff' if is_fixed else b'\x00') * len(data))

    def align(size: int) -> None:
        put(bytes(-(start + len(buf)) % size), False)

    put(count(len(names)))
    for name in names:
        raw = _cdr_string(name)
        align(4)
        put(count(len(raw)) + raw)
    values_at = -1
    for i in range(len(JOINT_STATE_ARRAYS)):
        align(4)
        put(count(len(names) if i == field else 0))
        if i == field:
            align(8)
            values_at = len(buf)
            put(bytes(8 * len(names)), False)
    return (len(buf), int.from_bytes(fixed, 'little'), int.from_bytes(buf, 'little'),
            values_at)


class JointStateDecoder:
    """One float64 array of a JointState whose names must be one of a few fixed lists.

    ``layouts``: (names, build) pairs; ``build(stamp_ns, values)`` makes the result from
    the values of ``field`` (a tuple, in the names' order). ``expected_names`` is what
    the wrong-names error says the names should be.

    Fast path: the names and counts are compared, padding excluded, as one masked
    integer against the layout's; then one unpack. Anything else (other frame ids are
    fine; non-empty other arrays, other names, malformed bytes) takes the general path,
    which walks the whole message and gives wire's errors.
    """

    __slots__ = ('field', 'expected_names', '_fast', '_by_names')

    def __init__(self, layouts: Sequence[tuple[Sequence[str], Callable]], field: str,
                 expected_names: Sequence[str]):
        self.field = field
        self.expected_names = list(expected_names)
        index = JOINT_STATE_ARRAYS.index(field)
        self._fast = []
        self._by_names = {}
        for names, build in layouts:
            names = tuple(names)
            if not names:
                raise ValueError('a JointState layout needs at least one name')
            # [little endian][(absolute offset of name >> 2) & 1]; absolute = payload + 4
            blocks = tuple(tuple(_joint_block(names, index, endian, 4 if j == 0 else 0)
                                 for j in (0, 1)) for endian in '><')
            values = tuple(struct.Struct(f'{endian}{len(names)}d') for endian in '><')
            self._fast.append((blocks, values, build))
            self._by_names[names] = build

    def decode(self, data):
        n = len(data)
        if n >= 16 and data[0] == 0 and data[1] <= 1:
            le = data[1]
            sec, nanosec, frame_length = _HEAD[le].unpack_from(data, 4)
            at = (19 + frame_length) & ~3
            for blocks, values, build in self._fast:
                size, fixed, expected, values_at = blocks[le][(at >> 2) & 1]
                if (at + size <= n
                        and int.from_bytes(data[at:at + size], 'little') & fixed == expected):
                    return build(sec * NS_PER_S + nanosec,
                                 values[le].unpack_from(data, at + values_at))
        return self._decode_general(data)

    def _decode_general(self, data):
        r = _Reader(data, 'JointState')
        stamp = r.stamp_ns('header.stamp')
        r.skip_string('header.frame_id')
        count = r.uint32('name (count)')
        r.need(4 * count, 'name')         # each string is at least its length
        names = [r.string(f'name[{i}]') for i in range(count)]
        arrays = {}
        for array in JOINT_STATE_ARRAYS:
            arrays[array] = r.float64s(r.uint32(f'{array} (count)'), array)
        # wire._named_values, in its order
        values = arrays[self.field]
        build = self._by_names.get(tuple(names))
        if build is None:
            raise MessageError(f'JointState names {names} are not {self.expected_names}')
        if len(values) != len(names):
            raise MessageError(f'JointState {self.field} has {len(values)} values, expected '
                               f'{len(names)}')
        return build(stamp, values)


class JointEntry(NamedTuple):
    """One named value of a command sent as a JointState: the joint name on the wire and
    the command's attribute. An ``optional`` entry may be left out of a message (the
    command's default then applies); the encoder always writes it."""

    joint: str
    attribute: str
    optional: bool = False


class NamedCommandCodec:
    """A command dataclass (a ``stamp_ns`` and float attributes) as a JointState whose
    names are the entries' joints, values in ``field`` in the entries' order, frame_id
    ''. Decoding accepts the names of all entries, or of all but the optional ones; the
    wrong-names error names all entries.
    """

    def __init__(self, cls: type, entries: Sequence[JointEntry], field: str = 'position'):
        self.cls, self.entries = cls, tuple(entries)
        attributes = [e.attribute for e in self.entries]
        getter = attrgetter(*attributes)
        self._values = getter if len(attributes) > 1 else (lambda cmd: (getter(cmd),))
        self._encoder = JointStateEncoder([e.joint for e in self.entries], field)
        accepted = [self.entries]
        if any(e.optional for e in self.entries):
            accepted.append(tuple(e for e in self.entries if not e.optional))
        self._decoder = JointStateDecoder(
            [([e.joint for e in ents], self._builder([e.attribute for e in ents]))
             for ents in accepted],
            field, [e.joint for e in self.entries])

    def _builder(self, attributes: list[str]) -> Callable[[int, tuple], Any]:
        cls = self.cls
        positional = [f.name for f in fields(cls)][1:1 + len(attributes)]
        if attributes == positional:
            return lambda stamp_ns, values: cls(stamp_ns, *values)
        return lambda stamp_ns, values: cls(stamp_ns, **dict(zip(attributes, values)))

    def encode(self, cmd) -> bytes:
        return self._encoder.encode(cmd.stamp_ns, self._values(cmd))

    def decode(self, data):
        return self._decoder.decode(data)


ATTITUDE_THRUST_ENTRIES = (
    JointEntry('roll', 'roll_rad'),
    JointEntry('pitch', 'pitch_rad'),
    JointEntry('yaw', 'yaw_rad'),
    JointEntry('thrust', 'thrust_n'),
    JointEntry('yaw_rate', 'yaw_rate_rad_s', optional=True),
)
ATTITUDE_THRUST = NamedCommandCodec(AttitudeThrustCommand, ATTITUDE_THRUST_ENTRIES, 'position')


def encode_attitude_thrust(cmd: AttitudeThrustCommand) -> bytes:
    """``serialize_message(wire.attitude_thrust_message(cmd))``: JointState, frame_id '',
    names roll pitch yaw thrust yaw_rate, position = [roll, pitch, yaw (rad), thrust (N),
    yaw rate (rad/s)], empty velocity and effort."""
    return ATTITUDE_THRUST.encode(cmd)


def decode_attitude_thrust(data) -> AttitudeThrustCommand:
    """``wire.attitude_thrust_command(deserialize_message(data, JointState))``."""
    return ATTITUDE_THRUST.decode(data)


@lru_cache(maxsize=None)
def _motor_speed_encoder(rotor_count: int) -> JointStateEncoder:
    return JointStateEncoder(rotor_names(rotor_count), 'velocity')


@lru_cache(maxsize=None)
def _motor_speed_decoder(rotor_count: int) -> JointStateDecoder:
    names = rotor_names(rotor_count)
    return JointStateDecoder([(names, MotorSpeedCommand)], 'velocity', names)


def encode_motor_speed(cmd: MotorSpeedCommand) -> bytes:
    """``serialize_message(wire.motor_speed_message(cmd))``: JointState, frame_id '',
    names rotor_0..rotor_{N-1}, velocity = the N rotor speeds (rad/s), empty position and
    effort (124 bytes for four rotors)."""
    return _motor_speed_encoder(len(cmd.rotor_speed_rad_s)).encode(cmd.stamp_ns,
                                                                    cmd.rotor_speed_rad_s)


def decode_motor_speed(data, rotor_count: int = 4) -> MotorSpeedCommand:
    """``wire.motor_speed_command(deserialize_message(data, JointState), rotor_count)``."""
    return _motor_speed_decoder(rotor_count).decode(data)


_NANS = repeat(float('nan'))


class StateEncoder:
    """A controller's internals as wire.state_message: JointState, frame_id '', the
    names given here (packed once), ``position`` = ``float(values.get(name, nan))``."""

    __slots__ = ('names', '_encoder')

    def __init__(self, names: Sequence[str]):
        self.names = tuple(names)
        self._encoder = JointStateEncoder(self.names, 'position')

    def encode(self, stamp_ns: int, values: Mapping[str, float]) -> bytes:
        return self._encoder.encode(stamp_ns, map(float, map(values.get, self.names, _NANS)))


@lru_cache(maxsize=64)
def _state_encoder(names: tuple[str, ...]) -> StateEncoder:
    return StateEncoder(names)


def encode_state(stamp_ns: int, names: Sequence[str], values: Mapping[str, float]) -> bytes:
    """``serialize_message(wire.state_message(stamp_ns, names, values))``; a publisher
    should hold a ``StateEncoder(names)`` (this caches 64 of them)."""
    return _state_encoder(tuple(names)).encode(stamp_ns, values)


# -- references --------------------------------------------------------------------------
class TrajectoryEncoder:
    """trajectory_msgs/MultiDOFJointTrajectory as wire.trajectory_message.

    Layout: Header (stamp = the first sample's; frame_id), joint_names = [joint_name],
    points (uint32 count), each point: transforms [1] (translation x y z m, rotation
    x y z w), velocities [1] (linear m/s, angular rad/s), accelerations [1] (linear
    m/s^2, angular rad/s^2), time_from_start (int32 sec, uint32 nanosec: the sample's
    stamp minus the first's). The struct for each number of points is made once.
    """

    __slots__ = ('frame_id', 'joint_name', '_structs')

    def __init__(self, frame_id: str = WORLD_FRAME, joint_name: str = 'base_link'):
        _cdr_string(frame_id), _cdr_string(joint_name)      # type check now, not later
        self.frame_id, self.joint_name = frame_id, joint_name
        self._structs: dict[int, tuple[Callable[..., bytes], bytes, bytes]] = {}

    def _struct(self, points: int):
        lay = _Layout()
        lay.time()
        lay.string(self.frame_id)
        lay.uint32_const(1)
        lay.string(self.joint_name)
        lay.uint32_const(points)
        for _ in range(points):
            for doubles in (7, 6, 6):       # transforms, velocities, accelerations
                lay.values('I', 4)          # their count, always 1
                lay.values('d', 8, doubles)
            lay.time()
        pack, (head, strings) = lay.build()
        entry = (pack.pack, head, strings)
        if len(self._structs) < 64:
            self._structs[points] = entry
        return entry

    def encode(self, samples: Sequence[ReferenceSample]) -> bytes:
        if not samples:
            raise ValueError('a trajectory needs at least one sample')
        pack, head, strings = self._structs.get(len(samples)) or self._struct(len(samples))
        first = samples[0].stamp_ns
        sec, nanosec = divmod(int(first), NS_PER_S)
        args = [head, sec, nanosec, strings]
        for s in samples:
            qw, qx, qy, qz = s.orientation_wxyz
            args += (1, *s.position_m, qx, qy, qz, qw,
                     1, *s.velocity_m_s, *s.angular_velocity_rad_s,
                     1, *s.acceleration_m_s2, *s.angular_acceleration_rad_s2,
                     *divmod(int(s.stamp_ns - first), NS_PER_S))
        try:
            return pack(*args)
        except struct.error as error:
            raise _encode_error('MultiDOFJointTrajectory', first, error,
                                *(s.stamp_ns - first for s in samples)) from error


_TRAJECTORY = TrajectoryEncoder()


def encode_trajectory(samples: Sequence[ReferenceSample], frame_id: str = WORLD_FRAME,
                      joint_name: str = 'base_link') -> bytes:
    """``serialize_message(wire.trajectory_message(samples, frame_id, joint_name))``,
    one or many points; other frame or joint names build a new encoder each call (a
    publisher should hold its ``TrajectoryEncoder``)."""
    if frame_id == WORLD_FRAME and joint_name == 'base_link':
        return _TRAJECTORY.encode(samples)
    return TrajectoryEncoder(frame_id, joint_name).encode(samples)


def decode_trajectory(data, receive_ns: int) -> list[ReferenceSample]:
    """``wire.reference_samples(deserialize_message(data, MultiDOFJointTrajectory),
    receive_ns)``: the whole message is read first (bytes rclpy would refuse raise here
    too), then the same rules apply (``wire.references_from_points``)."""
    r = _Reader(data, 'MultiDOFJointTrajectory')
    base_ns = r.stamp_ns('header.stamp')
    r.skip_string('header.frame_id')
    for i in range(r.uint32('joint_names (count)')):
        r.skip_string(f'joint_names[{i}]')
    points = []
    for i in range(r.uint32('points (count)')):
        where = f'points[{i}]'
        transforms = []
        for _ in range(r.uint32(f'{where}.transforms (count)')):
            x, y, z, qx, qy, qz, qw = r.float64s(7, f'{where}.transforms')
            transforms.append(((x, y, z), (qw, qx, qy, qz)))
        twists = []
        for key in ('velocities', 'accelerations'):
            values = []
            for _ in range(r.uint32(f'{where}.{key} (count)')):
                lx, ly, lz, ax, ay, az = r.float64s(6, f'{where}.{key}')
                values.append(((lx, ly, lz), (ax, ay, az)))
            twists.append(values)
        sec, nanosec = r.unpack('iI', 8, 4, f'{where}.time_from_start')
        points.append(wire.TrajectoryPoint(sec, sec * NS_PER_S + nanosec, transforms, *twists))
    return wire.references_from_points(base_ns, points, receive_ns)


# -- wind --------------------------------------------------------------------------------
def _wind_layout():
    lay = _Layout()
    lay.time()
    lay.string(WORLD_FRAME)
    lay.values('d', 8, 3)
    return lay.build()


_WIND, (_WIND_HEAD, _WIND_FRAME) = _wind_layout()


def encode_wind(stamp_ns: int, air_velocity_m_s) -> bytes:
    """``serialize_message(wire.wind_message(stamp_ns, air_velocity_m_s))``:
    geometry_msgs/Vector3Stamped, frame_id ``world``, vector = the air velocity x y z in
    the world frame (m/s), each through ``float`` (52 bytes)."""
    x, y, z = air_velocity_m_s
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    try:
        return _WIND.pack(_WIND_HEAD, sec, nanosec, _WIND_FRAME, float(x), float(y), float(z))
    except struct.error as error:
        raise _encode_error('Vector3Stamped', stamp_ns, error) from error
