"""Every node's message handlers fed random and extreme messages (hypothesis): nothing
raises, every published value is finite and within its limits, bad messages are counted.

The nodes are built in this process and never spin: the tests call their callbacks
directly, as the executor would, and capture what they publish.
"""
from __future__ import annotations

import math

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, Transform, Twist
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from conftest import next_domain_id
from fmfc_ros.model.vehicle import VehicleParams
from fmfc_ros.messages.wire import ATTITUDE_THRUST_NAMES, ROTOR_NAMES, to_time

PERIOD_NS = 10_000_000
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                      st.floats(-1e3, 1e3), st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324]))
sane_float = st.floats(-5.0, 5.0)
value = st.one_of(sane_float, any_float)
stamp = st.one_of(st.integers(0, 2000).map(lambda k: k * PERIOD_NS),       # control instants
                  st.integers(0, 2**62),                                   # anything, far future
                  st.just(0))


def unit_or_not():
    def normalised(q):
        n = math.sqrt(sum(c * c for c in q))
        return tuple(c / n for c in q) if n > 1e-3 and math.isfinite(n) else q
    raw = st.tuples(value, value, value, value)
    return st.one_of(raw.map(normalised), raw, st.just((0.0, 0.0, 0.0, 0.0)),
                     st.just((1.0, 0.0, 0.0, 0.0)))


def set_time(header, stamp_ns: int) -> None:
    header.stamp = to_time(min(stamp_ns, (2**31 - 1) * 10**9))


@st.composite
def odometry(draw):
    msg = Odometry()
    set_time(msg.header, draw(stamp))
    p = msg.pose.pose.position
    p.x, p.y, p.z = draw(value), draw(value), draw(value)
    q = msg.pose.pose.orientation
    q.w, q.x, q.y, q.z = draw(unit_or_not())
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    v.x, v.y, v.z, w.x, w.y, w.z = (draw(value) for _ in range(6))
    return msg


@st.composite
def trajectory(draw):
    msg = MultiDOFJointTrajectory()
    set_time(msg.header, draw(stamp))
    for _ in range(draw(st.integers(0, 4))):
        point = MultiDOFJointTrajectoryPoint()
        for _ in range(draw(st.integers(0, 2))):
            t = Transform()
            t.translation.x, t.translation.y, t.translation.z = draw(value), draw(value), draw(value)
            t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = draw(unit_or_not())
            point.transforms.append(t)
            twist = Twist()
            twist.linear.x, twist.linear.y, twist.linear.z = draw(value), draw(value), draw(value)
            point.velocities.append(twist)
            point.accelerations.append(twist)
        point.time_from_start.sec = draw(st.integers(-5, 100))
        point.time_from_start.nanosec = draw(st.integers(0, 999_999_999))
        msg.points.append(point)
    return msg


@st.composite
def pose(draw):
    msg = PoseStamped()
    set_time(msg.header, draw(stamp))
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = draw(value), draw(value), draw(value)
    q.w, q.x, q.y, q.z = draw(unit_or_not())
    return msg


def joint_state(names):
    @st.composite
    def build(draw):
        msg = JointState()
        set_time(msg.header, draw(stamp))
        msg.name = draw(st.one_of(st.just(list(names)), st.lists(st.sampled_from(
            list(names) + ['x', '']), max_size=6)))
        n = draw(st.one_of(st.just(len(names)), st.integers(0, 6)))
        values = [draw(value) for _ in range(n)]
        field = draw(st.sampled_from(['position', 'velocity', 'effort']))
        setattr(msg, field, values)
        if names is ROTOR_NAMES and draw(st.booleans()):
            msg.velocity = [draw(st.floats(0.0, 838.0)) for _ in range(4)]
        return msg
    return build()


@pytest.fixture(scope='module')
def nodes():
    """One of each node, in this process, on a domain of its own; nothing spins."""
    from fmfc_ros.nodes.attitude_controller import AttitudeControllerNode
    from fmfc_ros.nodes.metrics_recorder import MetricsRecorderNode
    from fmfc_ros.nodes.position_controller import PositionControllerNode
    from fmfc_ros.nodes.sim import SimNode
    rclpy.init(args=['--ros-args', '-p', 'reference_stream:=false'], domain_id=next_domain_id())
    built = {'position': PositionControllerNode(), 'attitude': AttitudeControllerNode(),
             'sim': SimNode(), 'recorder': MetricsRecorderNode()}
    sent = {}
    for key, node in built.items():
        for attr in ('command_publisher', 'state_publisher'):
            publisher = getattr(node, attr, None)
            if publisher is not None:
                sent[(key, attr)] = []
                # Commands and states go out as CDR bytes: read back as the messages.
                publisher.publish = lambda data, into=sent[(key, attr)]: into.append(
                    deserialize_message(data, JointState) if isinstance(data, bytes) else data)
    yield built, sent
    for node in built.values():
        node.destroy_node()
    rclpy.shutdown()


def clock_at(node) -> Clock:
    """A /clock tick at the node's current time."""
    return Clock(clock=to_time(node.get_clock().now().nanoseconds))


def check_attitude_thrust(msgs, loop) -> None:
    for m in msgs:
        assert list(m.name) == list(ATTITUDE_THRUST_NAMES)
        roll, pitch, yaw, thrust, yaw_rate = m.position
        assert all(math.isfinite(v) for v in m.position), list(m.position)
        assert abs(roll) <= loop.max_tilt_rad and abs(pitch) <= loop.max_tilt_rad
        assert 0.0 <= thrust <= loop.max_thrust_n
        assert abs(yaw_rate) <= loop.max_yaw_rate_rad_s


def check_finite_state(msgs) -> None:
    for m in msgs:
        assert len(m.name) == len(m.position)
        assert all(math.isfinite(v) for v in m.position), dict(zip(m.name, m.position))


@SETTINGS
@given(events=st.lists(st.one_of(odometry(), trajectory(), pose(), st.just('watchdog')),
                       min_size=1, max_size=12))
def test_position_controller_handlers(nodes, events):
    built, sent = nodes
    node = built['position']
    for event in events:
        if event == 'watchdog':
            node._on_clock_cdr(serialize_message(clock_at(node)))
        elif isinstance(event, Odometry):
            node._on_odometry_cdr(serialize_message(event))
        elif isinstance(event, PoseStamped):
            node._on_pose(event)
        else:
            node._on_trajectory_cdr(serialize_message(event))
    check_attitude_thrust(sent[('position', 'command_publisher')], node.loop.controller.loop)
    check_finite_state(sent[('position', 'state_publisher')])
    sent[('position', 'command_publisher')].clear()
    sent[('position', 'state_publisher')].clear()


@SETTINGS
@given(events=st.lists(st.one_of(odometry(), joint_state(ATTITUDE_THRUST_NAMES),
                                 st.just('watchdog')), min_size=1, max_size=12))
def test_attitude_controller_handlers(nodes, events):
    built, sent = nodes
    node = built['attitude']
    limit = VehicleParams.from_params(node.parameter_values(), 'test').max_rotor_speed_rad_s
    for event in events:
        if event == 'watchdog':
            node._on_clock_cdr(serialize_message(clock_at(node)))
        elif isinstance(event, Odometry):
            node._on_odometry_cdr(serialize_message(event))
        else:
            node._on_command_cdr(serialize_message(event))
    for m in sent[('attitude', 'command_publisher')]:
        assert list(m.name) == list(ROTOR_NAMES)
        assert len(m.velocity) == 4
        assert all(math.isfinite(v) and 0.0 <= v <= limit for v in m.velocity), list(m.velocity)
    check_finite_state(sent[('attitude', 'state_publisher')])
    sent[('attitude', 'command_publisher')].clear()
    sent[('attitude', 'state_publisher')].clear()


@SETTINGS
@given(commands=st.lists(joint_state(ROTOR_NAMES), min_size=1, max_size=12))
def test_simulator_accepts_only_motor_commands_of_the_documented_shape_and_range(nodes, commands):
    built, _ = nodes
    node = built['sim']
    for msg in commands:
        before = node.stats['commands_refused']
        node._on_motor_speed_cdr(serialize_message(msg))
        accepted = node.command is not None and node.stats['commands_refused'] == before
        if accepted:
            assert list(msg.name) == list(ROTOR_NAMES) and len(msg.velocity) == 4
        if node.command is not None:
            assert all(math.isfinite(s) and 0.0 <= s <= node.slots[0].max_speed
                       for s in node.command.rotor_speed_rad_s)
            assert node.command.stamp_ns <= node.loop.stamp_ns


@SETTINGS
@given(events=st.lists(st.one_of(odometry(), trajectory(), pose(),
                                 joint_state(ATTITUDE_THRUST_NAMES)), min_size=1, max_size=12))
def test_recorder_metrics_stay_finite_whatever_arrives(nodes, events):
    built, _ = nodes
    node = built['recorder']
    topics = {Odometry: 'ground_truth', MultiDOFJointTrajectory: 'trajectory',
              PoseStamped: 'pose', JointState: 'attitude_thrust'}
    before = node.stamped.metrics.result()
    for msg in events:
        topic = node.resolve_topic_name(node.topic(topics[type(msg)]))
        received = node.received[topic]
        node._on_raw(topic, serialize_message(msg))
        # Every message is counted, however bad (the bag stays faithful) ...
        assert node.received[topic] == received + 1
        result = node.stamped.metrics.result()
        assert math.isfinite(result.ise) and math.isfinite(result.isci)
        assert all(math.isfinite(v) and v >= 0.0 for v in result.rms_error_m)
        # ... and the metrics are integrals of squares: they never decrease.
        assert result.ise >= before.ise and result.isci >= before.isci
        before = result


def test_each_kind_of_bad_message_is_refused_counted_and_the_last_safe_output_kept(nodes):
    """The cases of the issue one by one, on the attitude controller (commands, odometry)
    and the position controller (trajectories)."""
    built, sent = nodes
    att, pos = built['attitude'], built['position']
    now = att.get_clock().now().nanoseconds // PERIOD_NS * PERIOD_NS

    def command(stamp_ns, names=ATTITUDE_THRUST_NAMES, values=(0.0, 0.0, 0.0, 7.0, 0.0)):
        msg = JointState(name=list(names), position=list(values))
        set_time(msg.header, stamp_ns)
        return msg

    def count(node, key):
        return node.rejections.counts.get(key, 0)
    att._on_command_cdr(serialize_message(command(now)))
    good = att.loop.command
    cases = [
        (command(now + PERIOD_NS, names=('roll', 'pitch', 'yaw')), 'command-shape'),        # names
        (command(now + PERIOD_NS, values=(0.0, 0.0, 7.0)), 'command-shape'),                # length
        (command(now, values=(0.0, 0.0, 0.0, 6.0, 0.0)), 'command-stamp'),                  # same stamp
        (command(now - PERIOD_NS), 'command-stamp'),                                          # past
        (command(now + 3600 * 10**9), 'command-stamp'),                                       # future
    ]
    for msg, key in cases:
        before = count(att, key)
        att._on_command_cdr(serialize_message(msg))
        assert count(att, key) == before + 1, key
        assert att.loop.command is good     # the last valid command is kept
    # An exact repeat (a latched publisher sending it again to a new subscriber): ignored.
    before = sum(att.rejections.counts.values())
    att._on_command_cdr(serialize_message(command(now)))
    assert sum(att.rejections.counts.values()) == before and att.loop.command is good
    # Odometry: zero quaternion, non-unit quaternion, NaN: refused, last rotor speeds held.
    sent[('attitude', 'command_publisher')].clear()
    for q in ((0.0, 0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 0.0)):
        msg = Odometry()
        now += PERIOD_NS
        set_time(msg.header, now)
        msg.pose.pose.orientation.w, msg.pose.pose.orientation.x = q[0], q[1]
        att._on_command_cdr(serialize_message(command(now)))   # the command for this instant is in
        before = count(att, 'input')
        att._on_odometry_cdr(serialize_message(msg))
        assert count(att, 'input') == before + 1
    for m in sent[('attitude', 'command_publisher')]:
        assert all(math.isfinite(v) and 0.0 <= v <= 838.0 for v in m.velocity)
    # A trajectory point with a negative time_from_start.
    traj = MultiDOFJointTrajectory()
    point = MultiDOFJointTrajectoryPoint(transforms=[Transform()])
    point.transforms[0].rotation.w = 1.0
    point.time_from_start.sec = -1
    traj.points = [point]
    before = count(pos, 'trajectory')
    pos._on_trajectory_cdr(serialize_message(traj))
    assert count(pos, 'trajectory') == before + 1


def test_the_header_stamp_is_read_from_cdr_bytes_without_deserialising():
    from fmfc_ros.messages.wire import MessageError, cdr_header_stamp_ns
    msg = Odometry()
    set_time(msg.header, 12 * 10**9 + 345_000_000)
    assert cdr_header_stamp_ns(serialize_message(msg)) == 12_345_000_000
    big_endian = b'\x00\x00\x00\x00' + (7).to_bytes(4, 'big') + (5).to_bytes(4, 'big')
    assert cdr_header_stamp_ns(big_endian) == 7 * 10**9 + 5
    for bad in (b'', b'\x00\x01\x00\x00', b'\x07\x01' + bytes(10)):
        with pytest.raises(MessageError, match='not a CDR message'):
            cdr_header_stamp_ns(bad)


def test_controllers_deserialise_only_the_odometry_of_control_instants(nodes):
    """A faster sensor's samples between control instants are dropped from the bytes;
    bytes that are not an Odometry are refused and counted; nothing raises."""
    built, _ = nodes
    for key in ('position', 'attitude'):
        node = built[key]
        sub = next(s for s in node.subscriptions if s.topic_name.endswith('odometry_sensor1/odometry'))
        seen = []
        offer = node.pairing.offer
        node.pairing.offer = lambda odom: seen.append(odom.stamp_ns)   # what reaches control
        try:
            stamps = [k * 1_000_000 for k in range(1000, 1021)]   # 1 kHz around t = 1 s
            for stamp in stamps:
                msg = Odometry()
                msg.pose.pose.orientation.w = 1.0
                set_time(msg.header, stamp)
                sub.callback(serialize_message(msg))
            before = node.rejections.counts.get('odometry-shape', 0)
            sub.callback(b'\x00\x01\x00\x00' + bytes(8) + b'\xff')   # control instant, truncated
            sub.callback(b'junk')
        finally:
            node.pairing.offer = offer
        assert seen == [1_000_000_000, 1_010_000_000, 1_020_000_000]
        assert node.rejections.counts.get('odometry-shape', 0) == before + 2


@pytest.mark.parametrize('key', ['position', 'attitude'])
def test_an_odometry_answered_already_is_answered_again_with_the_same_command(nodes, key):
    """Lockstep's resend heals a lost command: the simulator sends an instant's odometry
    again while its motor command is late, and a controller that already answered it sends
    that command again (the same message), since the one lost may be its own."""
    from fmfc_ros.nodes.attitude_controller import AttitudeControllerNode
    from fmfc_ros.nodes.position_controller import PositionControllerNode
    from fmfc_ros.model.samples import AttitudeThrustCommand
    from fmfc_ros.messages.cdr import encode_attitude_thrust
    from fmfc_ros.messages.wire import cdr_header_stamp_ns
    node = (PositionControllerNode if key == 'position' else AttitudeControllerNode)()
    try:
        sent = []
        node.command_publisher.publisher.publish = sent.append   # what goes on the wire
        stamp_ns = 2 * 10**9
        if key == 'attitude':
            node._on_command_cdr(encode_attitude_thrust(
                AttitudeThrustCommand(stamp_ns, 0.0, 0.0, 0.0, 7.0)))
        msg = Odometry()
        set_time(msg.header, stamp_ns)
        msg.pose.pose.position.z = 1.0
        msg.pose.pose.orientation.w = 1.0
        node._on_odometry_cdr(serialize_message(msg))
        assert len(sent) == 1 and cdr_header_stamp_ns(sent[0]) == stamp_ns
        node._on_odometry_cdr(serialize_message(msg))
        assert sent[1:] == [sent[0]]
        other = Odometry()
        other.header.stamp, other.pose.pose.orientation.w = msg.header.stamp, 1.0
        other.pose.pose.position.z = 1.5              # same stamp, another sample: refused
        node._on_odometry_cdr(serialize_message(other))
        assert len(sent) == 2
    finally:
        node.destroy_node()


@pytest.mark.parametrize('rotor_count', [3, 6, 8])
def test_the_simulator_refuses_a_command_for_another_rotor_count_naming_topic_and_count(
        nodes, rotor_count):
    built, _ = nodes
    node = built['sim']
    msg = JointState(name=[f'rotor_{i}' for i in range(rotor_count)],
                     velocity=[400.0] * rotor_count)
    set_time(msg.header, node.loop.stamp_ns)
    held, before = node.command, node.stats['commands_refused']
    messages = []
    original = node.rejections
    node.rejections = lambda key, text: messages.append(text)
    try:
        node._on_motor_speed_cdr(serialize_message(msg))
    finally:
        node.rejections = original
    assert node.stats['commands_refused'] == before + 1 and node.command == held
    assert 'command/motor_speed' in messages[0] and 'has 4 rotors' in messages[0], messages
