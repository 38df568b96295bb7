"""Message <-> sample conversions at the ROS boundary, lossless for the float64 fields.

The core works on ``fmfc_ros.model.samples``; the nodes convert with these functions only, so
a sample sent over DDS arrives with the same bits it left with. Incoming messages are
checked for shape (array lengths, joint names, time_from_start); values are checked by
the core. Invalid messages raise ``MessageError`` with the field at fault.
"""
from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Transform, Twist, Vector3, Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from fmfc_ros.model.samples import (NS_PER_S, AttitudeThrustCommand, MotorSpeedCommand,
                              OdometrySample, ReferenceSample)

ATTITUDE_THRUST_NAMES = ('roll', 'pitch', 'yaw', 'thrust', 'yaw_rate')
#: The names of a command without a yaw rate (another node's position controller): the
#: yaw rate is then 0.
ATTITUDE_THRUST_NAMES_WITHOUT_RATE = ATTITUDE_THRUST_NAMES[:4]


def rotor_names(rotor_count: int) -> tuple[str, ...]:
    """The joint names of ``command/motor_speed``: ``rotor_0 .. rotor_{N-1}``, in the order
    of the vehicle file's rotors (RotorS's motor numbers)."""
    return tuple(f'rotor_{i}' for i in range(rotor_count))


#: The Hummingbird's (four rotors).
ROTOR_NAMES = rotor_names(4)
WORLD_FRAME = 'world'


class MessageError(ValueError):
    """An incoming message of the wrong shape."""


# -- time --------------------------------------------------------------------------------
def to_time(stamp_ns: int) -> Time:
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def cdr_header_stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of a serialised message whose first field is a
    std_msgs/Header, read without deserialising it: after the 4-byte CDR encapsulation
    (``00 01`` little endian, ``00 00`` big endian) come int32 sec and uint32 nanosec."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise MessageError(f'not a CDR message with a header ({len(data)} bytes, '
                           f'encapsulation {bytes(data[:2]).hex() or "none"})')
    sec, nanosec = struct.unpack_from('<iI' if data[1] else '>iI', data, 4)
    return sec * NS_PER_S + nanosec


def from_time(t: Time) -> int:
    return t.sec * NS_PER_S + t.nanosec


def to_duration(duration_ns: int) -> Duration:
    sec, nanosec = divmod(int(duration_ns), NS_PER_S)
    return Duration(sec=sec, nanosec=nanosec)


def from_duration(d: Duration) -> int:
    return d.sec * NS_PER_S + d.nanosec


def clock_message(stamp_ns: int) -> Clock:
    return Clock(clock=to_time(stamp_ns))


# -- odometry ----------------------------------------------------------------------------
def odometry_message(sample: OdometrySample, child_frame_id: str) -> Odometry:
    """nav_msgs/Odometry: pose in ``world``, twist in the body frame (RotorS)."""
    msg = Odometry()
    msg.header.stamp = to_time(sample.stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = child_frame_id
    p = msg.pose.pose.position
    p.x, p.y, p.z = sample.position_m
    q = msg.pose.pose.orientation
    q.w, q.x, q.y, q.z = sample.orientation_wxyz
    v = msg.twist.twist.linear
    v.x, v.y, v.z = sample.linear_velocity_body_m_s
    w = msg.twist.twist.angular
    w.x, w.y, w.z = sample.angular_velocity_body_rad_s
    return msg


def odometry_sample(msg: Odometry) -> OdometrySample:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return OdometrySample(from_time(msg.header.stamp), (p.x, p.y, p.z), (q.w, q.x, q.y, q.z),
                          (v.x, v.y, v.z), (w.x, w.y, w.z))


# -- references --------------------------------------------------------------------------
def trajectory_message(samples: Sequence[ReferenceSample], frame_id: str = WORLD_FRAME,
                       joint_name: str = 'base_link') -> MultiDOFJointTrajectory:
    """Points relative to the first sample's time (header stamp = the time it is for)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = to_time(samples[0].stamp_ns)
    msg.header.frame_id = frame_id
    msg.joint_names = [joint_name]
    for s in samples:
        point = MultiDOFJointTrajectoryPoint()
        t = Transform()
        t.translation.x, t.translation.y, t.translation.z = s.position_m
        t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = s.orientation_wxyz
        velocity, acceleration = Twist(), Twist()
        velocity.linear.x, velocity.linear.y, velocity.linear.z = s.velocity_m_s
        velocity.angular.x, velocity.angular.y, velocity.angular.z = s.angular_velocity_rad_s
        acceleration.linear.x, acceleration.linear.y, acceleration.linear.z = s.acceleration_m_s2
        (acceleration.angular.x, acceleration.angular.y,
         acceleration.angular.z) = s.angular_acceleration_rad_s2
        point.transforms = [t]
        point.velocities = [velocity]
        point.accelerations = [acceleration]
        point.time_from_start = to_duration(s.stamp_ns - samples[0].stamp_ns)
        msg.points.append(point)
    return msg


def _xyz(v: Vector3) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


Vector3Tuple = tuple[float, float, float]


class TrajectoryPoint(NamedTuple):
    """One MultiDOFJointTrajectoryPoint as plain values (from a message or its bytes)."""

    time_from_start_sec: int
    offset_ns: int                       # time_from_start in ns
    transforms: list                     # [(translation xyz m, rotation wxyz)]
    velocities: list                     # [(linear xyz m/s, angular xyz rad/s)]
    accelerations: list                  # [(linear xyz m/s^2, angular xyz rad/s^2)]


_ZERO_TWIST = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def reference_samples(msg: MultiDOFJointTrajectory, receive_ns: int) -> list[ReferenceSample]:
    """The points of a (RotorS-style) trajectory at absolute times, in increasing time.

    The header stamp is the time of ``time_from_start = 0``. A zero stamp on a trajectory
    whose points have offsets means "now" (``receive_ns``), as RotorS treats it; a zero
    stamp on a set point (every offset zero) means time 0, i.e. in force at once and
    replacing whatever was queued, which is what "now" does too, without depending on
    when the message happens to be processed (a stream's first point, for t = 0, keeps
    its time). Velocities and accelerations may be omitted (zero).
    """
    def twist(t: Twist) -> tuple[Vector3Tuple, Vector3Tuple]:
        return _xyz(t.linear), _xyz(t.angular)
    return references_from_points(from_time(msg.header.stamp), [
        TrajectoryPoint(p.time_from_start.sec, from_duration(p.time_from_start),
                        [(_xyz(t.translation), (t.rotation.w, t.rotation.x, t.rotation.y,
                                                t.rotation.z)) for t in p.transforms],
                        [twist(v) for v in p.velocities], [twist(a) for a in p.accelerations])
        for p in msg.points], receive_ns)


def references_from_points(base_ns: int, points: list[TrajectoryPoint],
                           receive_ns: int) -> list[ReferenceSample]:
    """``reference_samples``'s rules on plain points (header stamp ``base_ns``)."""
    if not points:
        raise MessageError('trajectory has no points')
    if base_ns == 0 and any(p.offset_ns != 0 for p in points):
        base_ns = receive_ns
    out = []
    previous = None
    for i, point in enumerate(points):
        offset = point.offset_ns
        if point.time_from_start_sec < 0 or offset < 0:
            raise MessageError(f'trajectory point {i} has a negative time_from_start')
        if len(point.transforms) < 1:
            raise MessageError(f'trajectory point {i} has no transform')
        if len(point.velocities) > 1 or len(point.accelerations) > 1 or len(point.transforms) > 1:
            raise MessageError(f'trajectory point {i} has more than one joint; only one '
                               '(the vehicle) is supported')
        stamp = base_ns + offset
        if previous is not None and stamp < previous:
            raise MessageError(f'trajectory point {i} is earlier than point {i - 1}')
        previous = stamp
        translation, rotation_wxyz = point.transforms[0]
        linear_v, angular_v = point.velocities[0] if point.velocities else _ZERO_TWIST
        linear_a, angular_a = point.accelerations[0] if point.accelerations else _ZERO_TWIST
        out.append(ReferenceSample(stamp, translation, rotation_wxyz, linear_v, angular_v,
                                   linear_a, angular_a))
    return out


def pose_reference(msg: PoseStamped, receive_ns: int) -> ReferenceSample:  # noqa: ARG001
    """A set point: hold this pose from its stamp on, at rest (a zero stamp: at once)."""
    p, q = msg.pose.position, msg.pose.orientation
    stamp = from_time(msg.header.stamp)
    zero = (0.0, 0.0, 0.0)
    return ReferenceSample(stamp, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), zero, zero, zero, zero)


# -- commands ----------------------------------------------------------------------------
def _named_values(msg: JointState, names: Sequence[str], field: str) -> list[float]:
    values = list(getattr(msg, field))
    if list(msg.name) != list(names):
        raise MessageError(f'JointState names {list(msg.name)} are not {list(names)}')
    if len(values) != len(names):
        raise MessageError(f'JointState {field} has {len(values)} values, expected {len(names)}')
    return values


def attitude_thrust_message(cmd: AttitudeThrustCommand) -> JointState:
    msg = JointState()
    msg.header.stamp = to_time(cmd.stamp_ns)
    msg.name = list(ATTITUDE_THRUST_NAMES)
    msg.position = [cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad, cmd.thrust_n, cmd.yaw_rate_rad_s]
    return msg


def attitude_thrust_command(msg: JointState) -> AttitudeThrustCommand:
    """``roll, pitch, yaw, thrust[, yaw_rate]`` in ``position`` (rad, rad, rad, N, rad/s);
    without a yaw rate (another node's position controller) it is 0."""
    names = tuple(msg.name)
    if names not in (ATTITUDE_THRUST_NAMES, ATTITUDE_THRUST_NAMES_WITHOUT_RATE):
        raise MessageError(f'JointState names {list(names)} are not {list(ATTITUDE_THRUST_NAMES)}')
    values = _named_values(msg, names, 'position')
    return AttitudeThrustCommand(from_time(msg.header.stamp), *values)


def motor_speed_message(cmd: MotorSpeedCommand) -> JointState:
    msg = JointState()
    msg.header.stamp = to_time(cmd.stamp_ns)
    msg.name = list(rotor_names(len(cmd.rotor_speed_rad_s)))
    msg.velocity = list(cmd.rotor_speed_rad_s)
    return msg


def motor_speed_command(msg: JointState, rotor_count: int = 4) -> MotorSpeedCommand:
    """The rotor speeds of a vehicle with ``rotor_count`` rotors; MessageError for other
    names (another count) naming both."""
    return MotorSpeedCommand(from_time(msg.header.stamp),
                             tuple(_named_values(msg, rotor_names(rotor_count), 'velocity')))


def state_message(stamp_ns: int, names: Sequence[str], values: dict[str, float]) -> JointState:
    """A controller's internals as a named JointState (values in ``position``)."""
    msg = JointState()
    msg.header.stamp = to_time(stamp_ns)
    msg.name = list(names)
    msg.position = [float(values.get(n, float('nan'))) for n in names]
    return msg


def wind_message(stamp_ns: int, air_velocity_m_s) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = to_time(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in air_velocity_m_s)
    return msg


def metrics_message(stamp_ns: int, name: str, values: dict[str, object],
                    level: bytes = DiagnosticStatus.OK, message: str = '') -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = to_time(stamp_ns)
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id='fmfc_ros')
    status.values = [KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v))
                     for k, v in values.items()]
    msg.status = [status]
    return msg


def metrics_values(msg: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for status in msg.status for kv in status.values}
