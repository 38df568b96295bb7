"""The Foxglove bridge's rules (fmfc_ros.foxglove.rules) and JSON -> ROS messages
(fmfc_ros.messages.from_json), without a server or a graph."""
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.foxglove.rules import (CONTROL_OPTION, AddressError, FloodGuard,
                                     ParameterValueError, SubscriptionPlan,
                                     client_channel_refusal, client_pose_z_m, client_stamp_ns,
                                     coerce_parameter, control_policy, is_loopback,
                                     parse_address, served_topics, split_parameter_name,
                                     websocket_url)
from fmfc_ros.messages.from_json import message_from_json
from fmfc_ros.messages.wire import MessageError


@pytest.mark.parametrize('text, expected', [
    ('', ('127.0.0.1', 8765)), ('9000', ('127.0.0.1', 9000)), ('0', ('127.0.0.1', 0)),
    ('0.0.0.0:8765', ('0.0.0.0', 8765)), ('localhost', ('localhost', 8765)),
    ('[::1]:9001', ('::1', 9001)), ('[::1]', ('::1', 8765)), ('::1', ('::1', 8765)),
])
def test_listen_address_takes_port_host_or_both(text, expected):
    assert parse_address(text, '127.0.0.1', 8765) == expected


@pytest.mark.parametrize('text', ['70000', 'host:port', ':8765', '[::1', '[::1]x'])
def test_bad_listen_addresses_are_refused_with_the_text(text):
    with pytest.raises(AddressError, match=text.replace('[', r'\[')):
        parse_address(text, '127.0.0.1', 8765)


def test_websocket_url_brackets_ipv6_hosts():
    assert websocket_url('127.0.0.1', 8765) == 'ws://127.0.0.1:8765'
    assert websocket_url('::1', 1) == 'ws://[::1]:1'


def test_topic_filter_includes_then_excludes_full_names():
    serves = served_topics(['/hummingbird/.*', '/clock'], ['.*/lockstep/.*'])
    assert serves('/clock') and serves('/hummingbird/metrics')
    assert not serves('/hummingbird/lockstep/ready') and not serves('/rosout')
    with pytest.raises(ValueError, match='serve_exclude'):
        served_topics(['.*'], ['('])


ALLOWED = {'/hummingbird/command/pose': 'geometry_msgs/msg/PoseStamped'}


def test_client_channels_only_on_allowed_topics_in_cdr_or_json():
    assert client_channel_refusal('/hummingbird/command/pose', 'json',
                                  'geometry_msgs/msg/PoseStamped', ALLOWED) is None
    assert client_channel_refusal('/hummingbird/command/pose', 'cdr',
                                  'geometry_msgs/PoseStamped', ALLOWED) is None   # ROS 1 name
    assert client_channel_refusal('/hummingbird/command/pose', 'json', '', ALLOWED) is None
    assert 'only to /hummingbird/command/pose' in client_channel_refusal(
        '/hummingbird/command/motor_speed', 'cdr', 'sensor_msgs/msg/JointState', ALLOWED)
    assert "encoding 'protobuf'" in client_channel_refusal(
        '/hummingbird/command/pose', 'protobuf', 'foxglove.PoseInFrame', ALLOWED)
    assert "schema 'sensor_msgs/msg/JointState'" in client_channel_refusal(
        '/hummingbird/command/pose', 'cdr', 'sensor_msgs/msg/JointState', ALLOWED)


def test_client_stamps_keep_sim_times_and_zero_wall_clock_ones():
    now, lead = 5_000_000_000, 1_000_000_000
    assert client_stamp_ns(0, now, lead) == 0
    assert client_stamp_ns(4_000_000_000, now, lead) == 4_000_000_000
    assert client_stamp_ns(6_000_000_000, now, lead) == 6_000_000_000
    assert client_stamp_ns(1_797_000_000 * 10 ** 9, now, lead) == 0     # a wall clock
    assert client_stamp_ns(-5, now, lead) == 0


def test_a_pose_on_the_ground_plane_is_flown_at_the_configured_height():
    assert client_pose_z_m(0.0, 1.0) == 1.0
    assert client_pose_z_m(0.5, 1.0) == 0.5 and client_pose_z_m(-0.0, 0.0) == 0.0


@pytest.mark.parametrize('kind, given, expected', [
    ('double', 3, 3.0), ('double', 0.5, 0.5), ('integer', 4.0, 4), ('integer', 7, 7),
    ('bool', True, True), ('string', 'ipd', 'ipd'), ('double_array', [1, 2.5], [1.0, 2.5]),
    ('string_array', ['a'], ['a']), ('integer_array', [1, 2.0], [1, 2]),
])
def test_client_values_become_the_parameters_ros_type(kind, given, expected):
    value = coerce_parameter(kind, given, 'p')
    assert value == expected and type(value) is type(expected)


@pytest.mark.parametrize('kind, given', [
    ('double', 'x'), ('double', True), ('double', float('inf')), ('integer', 1.5),
    ('bool', 1), ('string', 3), ('double_array', 2.0), ('double_array', [1, 'a']),
])
def test_values_of_the_wrong_type_are_refused_naming_the_parameter(kind, given):
    with pytest.raises(ParameterValueError, match="parameter 'p"):
        coerce_parameter(kind, given, 'p')


def test_parameter_names_split_into_node_and_parameter():
    nodes = ['/hummingbird/position_controller', '/hummingbird/position']
    assert split_parameter_name('/hummingbird/position_controller.fipd.kp_scale', nodes) == (
        '/hummingbird/position_controller', 'fipd.kp_scale')
    assert split_parameter_name('/hummingbird/position.x', nodes) == ('/hummingbird/position', 'x')
    assert split_parameter_name('/other/node.x', nodes) is None
    assert split_parameter_name('/hummingbird/position_controller.', nodes) is None


def test_subscriptions_linger_after_the_last_viewer_and_are_not_churned():
    plan = SubscriptionPlan(linger_s=2.0)
    assert plan.update({'/a'}, set(), 0.0) == ({'/a'}, set())
    # A viewer toggling its subscription: the ROS subscription stays.
    for t in (0.1, 0.2, 0.3):
        assert plan.update(set() if t != 0.2 else {'/a'}, {'/a'}, t) == (set(), set())
    assert plan.update(set(), {'/a'}, 2.1) == (set(), set())
    assert plan.update(set(), {'/a'}, 2.3) == (set(), {'/a'})
    assert plan.update(set(), set(), 2.4) == (set(), set())


def test_a_flood_is_reported_once_per_episode():
    guard = FloodGuard(limit_per_s=10)
    starts = [guard.note(1, i * 0.01) for i in range(100)]     # 100 requests a second
    assert starts.count(True) == 1 and guard.flooding(1)
    assert not any(guard.note(2, i * 0.5) for i in range(10))  # 2 a second: fine
    guard.note(1, 5.0)                                         # calm again
    assert not guard.flooding(1)
    assert [guard.note(1, 6.0 + i * 0.01) for i in range(100)].count(True) == 1


def test_json_pose_becomes_the_same_cdr_as_the_message():
    msg = message_from_json(PoseStamped, b'{"header": {"stamp": {"sec": 3, "nsec": 5}, '
                            b'"frame_id": "world"}, "pose": {"position": {"x": 1, "y": -0.5, '
                            b'"z": 1.2}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}}')
    expected = PoseStamped()
    expected.header.stamp.sec, expected.header.stamp.nanosec = 3, 5
    expected.header.frame_id = 'world'
    expected.pose.position.x, expected.pose.position.y, expected.pose.position.z = 1.0, -0.5, 1.2
    expected.pose.orientation.w = 1.0
    assert deserialize_message(serialize_message(msg), PoseStamped) == expected


def test_json_trajectory_with_nested_lists():
    msg = message_from_json(MultiDOFJointTrajectory, '{"joint_names": ["base_link"], "points": '
                            '[{"transforms": [{"translation": {"x": 2}}], '
                            '"time_from_start": {"sec": 1, "nanosec": 5}}]}')
    assert msg.points[0].transforms[0].translation.x == 2.0
    assert msg.points[0].time_from_start.nanosec == 5


@pytest.mark.parametrize('text, fragment', [
    ('{"pose": {"position": {"x": "one"}}}', 'command/pose.pose.position.x: expected a number'),
    ('{"pose": {"positon": {}}}', 'command/pose.pose.positon: geometry_msgs/msg/Pose has no'),
    ('{"header": {"stamp": {"sec": 1e12}}}', 'outside int32'),
    ('{"header": {"stamp": {"sec": 1.5}}}', 'expected an integer'),
    ('{"header": {"frame_id": 3}}', 'expected a string'),
    ('[1, 2]', 'expected an object'),
    ('{"pose": ', 'not valid JSON'),
    (b'\xff\xfe', 'not valid JSON'),
])
def test_bad_json_names_the_field(text, fragment):
    with pytest.raises(MessageError, match=fragment.replace('(', r'\(')):
        message_from_json(PoseStamped, text, 'command/pose')


@pytest.mark.parametrize('type_name, stamped', [
    ('nav_msgs/msg/Odometry', True), ('rosgraph_msgs/msg/Clock', True),
    ('sensor_msgs/msg/JointState', True), ('rcl_interfaces/msg/Log', True),
    ('std_msgs/msg/String', False), ('geometry_msgs/msg/Vector3', False),
])
def test_types_whose_cdr_starts_with_their_stamp(type_name, stamped):
    from fmfc_ros.bag.msgdefs import starts_with_stamp
    assert starts_with_stamp(type_name) is stamped


@pytest.mark.parametrize('host', ['127.0.0.1', '127.0.0.2', '127.255.255.254', '::1', '[::1]',
                                  'localhost', 'LOCALHOST'])
def test_loopback_is_127_0_0_0_8_and_1_and_localhost(host):
    assert is_loopback(host)


@pytest.mark.parametrize('host', ['0.0.0.0', '::', '128.0.0.1', '126.255.255.255', '10.0.0.5',
                                  '192.168.1.2', '::2', 'fe80::1', 'example.org', 'my-laptop', ''])
def test_every_other_address_and_name_is_not_loopback(host):
    assert not is_loopback(host)


@pytest.mark.parametrize('host, setting, allowed, exposed', [
    ('127.0.0.1', 'auto', True, False), ('::1', 'auto', True, False),
    ('0.0.0.0', 'auto', False, False), ('192.168.1.2', 'auto', False, False),
    ('0.0.0.0', 'allow', True, True), ('127.0.0.1', 'allow', True, False),
    ('127.0.0.1', 'refuse', False, False), ('0.0.0.0', 'refuse', False, False),
])
def test_clients_steer_on_loopback_or_when_allowed_and_never_when_refused(host, setting, allowed,
                                                                          exposed):
    policy = control_policy(host, setting)
    assert (policy.allowed, policy.exposed) == (allowed, exposed)


def test_a_refusal_names_why_and_the_option_that_allows_steering():
    elsewhere = control_policy('0.0.0.0', 'auto').refusal('setParameters x')
    assert elsewhere.startswith('setParameters x refused: this Foxglove bridge is read-only')
    assert 'it serves 0.0.0.0, not a loopback address' in elsewhere and CONTROL_OPTION in elsewhere
    assert '--foxglove-control' in CONTROL_OPTION and 'client_control: allow' in CONTROL_OPTION
    assert 'client_control is refuse' in control_policy('127.0.0.1', 'refuse').refusal('x')
