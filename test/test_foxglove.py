"""fmfc launch --foxglove: the graph served live over the Foxglove WebSocket protocol, probed
with a client written from the protocol's spec (foxglove_client.py), over loopback."""
import base64
import json
import math
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from fmfc_ros.bag.msgdefs import full_text
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.engine.flight import simulate
from fmfc_ros.foxglove.rules import CONTROL_OPTION
from fmfc_ros.graph.node_types import node_type
from foxglove_client import (RESUBSCRIBE_AFTER_S, FoxgloveClient, decode, double, free_port,
                             message_fields)

pytestmark = pytest.mark.dds

NS = '/hummingbird'
ODOMETRY = f'{NS}/odometry_sensor1/odometry'
STATE = f'{NS}/position_controller/state'
CONTROLLER_TYPE = f'{NS}/position_controller.controller_type'
SCENE = node_type('foxglove_bridge').defaults()['scene_topic']
PERIOD_NS = 10_000_000


class Launch:
    """``fmfc launch --foxglove PORT ...`` in the background, its logs kept."""

    def __init__(self, out: Path, *args: str) -> None:
        self.port = free_port()
        self.log_path = out.parent / f'{out.name}.log'
        self.log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out), '--json',
             '--no-bag', '--foxglove', str(self.port), *args],
            stdout=self.log, stderr=subprocess.STDOUT, text=True)
        self.url = f'ws://127.0.0.1:{self.port}'

    def client(self) -> FoxgloveClient:
        return FoxgloveClient.connect(self.url, alive=lambda: self.proc.poll() is None)

    def finish(self, timeout_s: float = 300.0) -> dict:
        try:
            code = self.proc.wait(timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self.log.close()
        text = self.log_path.read_text()
        assert code == 0, text[-5000:]
        assert 'Traceback' not in text, text[-5000:]
        return json.loads(text.strip().splitlines()[-1])

    def lines(self, fragment: str) -> list[str]:
        return [line for line in self.log_path.read_text().splitlines() if fragment in line]


def header_stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_lockstep_flight_is_served_in_native_ros2_form_and_keeps_the_engines_numbers(
        ros_domain, tmp_path):
    # 20 s: 2000 odometry samples, of which the client must be served 300 however late it
    # subscribes on a loaded machine.
    launch = Launch(tmp_path / 'run', '--duration', '20')
    client = launch.client()
    try:
        info = client.server_info
        assert {'time', 'parameters', 'clientPublish'} <= set(info['capabilities'])
        assert {'cdr', 'json'} <= set(info['supportedEncodings'])
        channel = client.wait_channel(ODOMETRY)
        assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == (
            'cdr', 'ros2msg', 'nav_msgs/msg/Odometry')
        assert channel['schema'] == full_text('nav_msgs/msg/Odometry')   # the bags' text
        for topic in ('/clock', f'{NS}/ground_truth/odometry', f'{NS}/command/motor_speed',
                      f'{NS}/command/trajectory', STATE, f'{NS}/metrics'):
            client.wait_channel(topic)
        odometry, scene = client.subscribe(ODOMETRY), client.subscribe(SCENE)
        assert client.pump(lambda: len(client.messages[odometry]) >= 300
                           and len(client.messages[scene]) >= 10, 240.0)
        scene_schema = message_fields(client.channel(SCENE)['schema'])
        served = list(client.messages[odometry])
        served_scene = client.messages[scene][-1].payload
        # The time frames follow /clock, another topic: the one for the last odometry
        # served may still be on its way when the client has its 300 samples.
        last_ns = header_stamp_ns(deserialize_message(served[-1].payload, Odometry))
        assert client.pump(lambda: client.time_ns is not None
                           and client.time_ns >= last_ns - PERIOD_NS, 60.0), client.time_ns
        time_frames = client.time_ns
    finally:
        client.close()
    report = launch.finish()

    msgs = [deserialize_message(m.payload, Odometry) for m in served]
    stamps = [header_stamp_ns(m) for m in msgs]
    assert stamps == sorted(stamps) and len(set(stamps)) >= 250
    assert stamps[-1] - stamps[0] >= 250 * PERIOD_NS              # sim time advances
    # Each message goes out with its own stamp as the log time: the sim time it is for.
    assert [m.log_time_ns for m in served] == stamps
    assert time_frames is not None and time_frames >= stamps[-1] - PERIOD_NS

    update = decode(served_scene, 'foxglove.SceneUpdate', scene_schema)
    entities = {e['id'][0].decode(): e for e in update['entities']}
    assert {'vehicle', 'reference', 'path_ahead'} <= set(entities)
    assert any(i.startswith('flown_path/') for i in entities)
    vehicle = entities['vehicle']
    assert vehicle['frame_id'][0] == b'world'
    body_z = double(vehicle['cubes'][0]['pose'][0]['position'][0]['z'][0])
    assert 0.0 < body_z < 2.0
    # The path ahead is the generator's trajectory (read from its parameters), sampled
    # over scene.path_ahead_s, not just the few points it has published ahead.
    ahead = entities['path_ahead']['lines'][0]['points']
    assert len(ahead) == node_type('foxglove_bridge').defaults()['scene.path_ahead_points']

    engine = simulate(RunSpec(duration_s=20.0)).summary().as_dict()
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    assert report['samples'] == engine['samples']


def _state(received) -> dict[str, float]:
    msg = deserialize_message(received.payload, JointState)
    return {'stamp_ns': header_stamp_ns(msg), **dict(zip(msg.name, msg.position))}


def test_parameters_swap_the_controller_mid_flight_and_refusals_carry_the_nodes_reason(
        ros_domain, tmp_path):
    table4 = node_type('position_controller').defaults(NS)['ipd.kp']
    # Steering with the option that allows it anywhere (on loopback it is allowed anyway).
    launch = Launch(tmp_path / 'run', '--duration', '30', '--foxglove-control')
    client = launch.client()
    try:
        assert 'clientPublish' in client.server_info['capabilities']
        state = client.subscribe(STATE)
        # In the air, on the square's first leg (the take-off starts at 5 s), and FiPD's
        # states served: the bridge forwards them once its own subscription has matched the
        # controller's, which under load came later (a run of `pytest -n 2` had none by the
        # swap), so the swap waits for one flying state.
        assert client.pump(lambda: (client.time_ns or 0) >= 12_000_000_000 and any(
            not _state(m)['idle'] for m in client.messages[state][-5:]), 180.0)
        everything = client.get_parameters([])
        assert everything[CONTROLLER_TYPE] == 'fipd'
        assert everything[f'{NS}/position_controller.ipd.kp'] == table4
        refused = client.set_parameters({CONTROLLER_TYPE: 'lqr'})
        assert refused == {CONTROLLER_TYPE: 'fipd'}
        reason = [s for s in client.statuses if s['level'] == 2][-1]['message']
        assert "'lqr'" in reason and 'fipd, ipd, fuzzy_pid' in reason, reason
        wrong_type = client.set_parameters({CONTROLLER_TYPE: 3})
        assert wrong_type == {CONTROLLER_TYPE: 'fipd'}
        assert 'is not a string' in client.statuses[-1]['message']
        assert client.set_parameters({CONTROLLER_TYPE: 'ipd'}) == {CONTROLLER_TYPE: 'ipd'}
        swapped_at = client.time_ns
        assert client.get_parameters([CONTROLLER_TYPE]) == {CONTROLLER_TYPE: 'ipd'}
        assert client.pump(lambda: _state(client.messages[state][-1])['stamp_ns']
                           > swapped_at + 3_000_000_000, 180.0)
        states = [_state(m) for m in client.messages[state]]
    finally:
        client.close()
    report = launch.finish()
    kp = lambda s: [s[f'kp_{a}'] for a in 'xyz']  # noqa: E731
    flying = [s for s in states if s['stamp_ns'] > 7_000_000_000 and not s['idle']]
    before = [s for s in flying if s['stamp_ns'] < swapped_at]
    after = [s for s in flying if s['stamp_ns'] > swapped_at + 500_000_000]
    # FiPD schedules its gains; iPD flies Table 4's constants (the same internal names).
    assert before and any(kp(s) != table4 for s in before)
    assert after and all(kp(s) == table4 for s in after), [kp(s) for s in after][:3]
    assert max(report['max_abs_error_m']) < 0.5
    assert launch.lines('a Foxglove client set /hummingbird/position_controller.controller_type')


def test_poses_published_from_foxglove_fly_an_external_reference_flight_there(
        ros_domain, tmp_path):
    climb, target = (0.0, 0.0, 1.0), (0.5, -0.3, 1.0)
    launch = Launch(tmp_path / 'run', '--trajectory', 'external', '--duration', '25')
    client = launch.client()
    try:
        client.wait_channel(ODOMETRY)
        refused = client.advertise(f'{NS}/command/motor_speed', 'cdr', 'sensor_msgs/msg/JointState')
        assert client.pump(lambda: any('motor_speed' in s['message'] and s['level'] == 2
                                       for s in client.statuses), 60.0)
        client.publish(refused, serialize_message(JointState()))
        pose = client.advertise(f'{NS}/command/pose', 'json', 'geometry_msgs/msg/PoseStamped')

        def send(position):
            # Stamped with a wall clock, as a viewer may: the bridge makes it "now".
            client.publish(pose, json.dumps({
                'header': {'stamp': {'sec': int(time.time()), 'nsec': 0}, 'frame_id': 'world'},
                'pose': {'position': dict(zip('xyz', position)),
                         'orientation': {'x': 0, 'y': 0, 'z': 0, 'w': 1}}}).encode())
        # The vehicle idles on the ground until the first reference: up, then across (a
        # step of both at once from the ground flips it: FiPD's gains saturate).
        assert client.pump(lambda: (client.time_ns or 0) >= 1_000_000_000, 180.0)
        send(climb)
        assert client.pump(lambda: (client.time_ns or 0) >= 8_000_000_000, 180.0)
        send(target)
    finally:
        client.close()
    launch.finish()
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['final_reference_m'] == list(target)
    assert math.dist(summary['final_position_m'], target) < 0.05
    assert len(launch.lines('client channel on \'/hummingbird/command/motor_speed\' refused')) == 1
    assert len(launch.lines('message on refused channel')) == 1


def test_a_read_only_bridge_serves_the_flight_refuses_steering_and_leaves_the_numbers(
        ros_domain, tmp_path):
    """client_control forced to refuse on a loopback port (no host interface touched):
    the bridge is what it is on any other address by default. It serves topics and
    parameter reads; it advertises no ClientPublish, so the SDK refuses a client's
    channel; it refuses a parameter set naming the option that allows it, and tells each
    client so when it first subscribes. The flight is the engine's, bit for bit."""
    launch = Launch(tmp_path / 'run', '--duration', '20',
                    '--set', 'foxglove_bridge.client_control=refuse')
    client = launch.client()
    far = (1.5, -1.5, 0.5)
    try:
        assert 'clientPublish' not in client.server_info['capabilities']
        assert {'time', 'parameters'} <= set(client.server_info['capabilities'])
        odometry = client.subscribe(ODOMETRY)
        assert client.pump(lambda: client.messages[odometry] and
                           (client.time_ns or 0) >= 5_000_000_000, 180.0)
        notices = [s['message'] for s in client.statuses if 'read-only' in s['message']]
        assert notices and CONTROL_OPTION in notices[0], client.statuses
        assert client.get_parameters([CONTROLLER_TYPE]) == {CONTROLLER_TYPE: 'fipd'}
        assert client.set_parameters({CONTROLLER_TYPE: 'ipd'}) == {CONTROLLER_TYPE: 'fipd'}
        refusal = [s['message'] for s in client.statuses
                   if s['message'].startswith(f'setParameters {CONTROLLER_TYPE} refused')]
        assert refusal and 'read-only (client_control is refuse)' in refusal[0], client.statuses
        assert CONTROL_OPTION in refusal[0]
        assert client.get_parameters([CONTROLLER_TYPE]) == {CONTROLLER_TYPE: 'fipd'}
        pose = client.advertise(f'{NS}/command/pose', 'json', 'geometry_msgs/msg/PoseStamped')
        assert client.pump(lambda: any('clientPublish' in s['message'] for s in client.statuses),
                           60.0), client.statuses
        client.publish(pose, json.dumps({
            'header': {'stamp': {'sec': 0, 'nsec': 0}, 'frame_id': 'world'},
            'pose': {'position': dict(zip('xyz', far)),
                     'orientation': {'x': 0, 'y': 0, 'z': 0, 'w': 1}}}).encode())
        client.pump(lambda: False, 1.0)
    finally:
        client.close()
    report = launch.finish()
    engine = simulate(RunSpec(duration_s=20.0)).summary().as_dict()
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    assert len(launch.lines('read-only: Foxglove clients may watch, not steer')) == 1
    assert not launch.lines('a Foxglove client set') and not launch.lines('may steer the flight')


def _raw_handshake(port: int) -> socket.socket:
    s = socket.create_connection(('127.0.0.1', port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f'GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n'
               f'Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n'
               'Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n').encode())
    assert b' 101 ' in s.recv(4096)
    return s


def test_bad_clients_are_dropped_with_one_line_each_and_the_flight_is_unchanged(
        ros_domain, tmp_path):
    launch = Launch(tmp_path / 'run', '--duration', '20')
    good = launch.client()
    try:
        odometry = good.subscribe(ODOMETRY)
        assert good.pump(lambda: good.messages[odometry], 120.0)
        # Closed mid-message: a frame announcing 1000 bytes, 10 sent.
        s = _raw_handshake(launch.port)
        closed_port = s.getsockname()[1]
        s.sendall(bytes([0x82, 0x80 | 126]) + struct.pack('>H', 1000) + os.urandom(4) + b'x' * 10)
        s.close()
        # Malformed frames: not JSON, an unknown binary opcode, an unknown channel.
        bad = FoxgloveClient.connect(launch.url)
        bad.ws.send('{not json')
        bad.ws.send(b'\x09garbage')
        bad.send({'op': 'subscribe', 'subscriptions': [{'id': 1, 'channelId': 99999}]})
        # Flooding subscribe/unsubscribe.
        channel = bad.wait_channel(ODOMETRY)['id']
        for i in range(500):
            bad.send({'op': 'subscribe', 'subscriptions': [{'id': 1000 + i, 'channelId': channel}]})
            bad.send({'op': 'unsubscribe', 'subscriptionIds': [1000 + i]})
        bad.pump(lambda: False, 2.0)
        # A huge frame (17 MiB): the server closes the connection.
        huge = FoxgloveClient.connect(launch.url)
        try:
            huge.ws.send('x' * (17 << 20))
        except Exception:   # noqa: BLE001 - the server may close while it is sent
            pass
        assert huge.pump(lambda: huge.ws.state.name == 'CLOSED', 30.0)
        # The good client is still served.
        count = len(good.messages[odometry])
        assert good.pump(lambda: len(good.messages[odometry]) > count + 50, 120.0)
        bad.close()
    finally:
        good.close()
    report = launch.finish()
    engine = simulate(RunSpec(duration_s=20.0)).summary().as_dict()
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    assert len(launch.lines(f'client 127.0.0.1:{closed_port}:')) == 1
    assert len(launch.lines('floods subscribe/unsubscribe')) == 1
    assert len(launch.lines('Message too long')) == 1
    assert len(launch.lines('key must be a string')) == 1
    assert len(launch.lines('Unknown binary opcode')) == 1


class _SentFrames:
    """Stands in for the client's WebSocket: keeps what the client sends."""

    def __init__(self):
        self.sent: list[dict] = []

    def send(self, text: str) -> None:
        self.sent.append(json.loads(text))


def test_the_client_subscribes_again_only_when_refused_for_a_channel_it_saw_advertised():
    """The tests' client and the SDK race of docs/foxglove.md: the refusal of an advertised
    channel is answered with the same subscription again, each try later than the one
    before (RESUBSCRIBE_AFTER_S), and no more tries than that lists; the refusal of a
    channel never advertised, or withdrawn, is left as it is."""
    ws = _SentFrames()
    client = FoxgloveClient('ws://unused', ws)

    def frame(op: str, **fields) -> None:
        client._handle(json.dumps({'op': op, **fields}))

    def refused(channel_id: int) -> float:
        frame('status', level=2, message=f'Unknown channel ID: {channel_id}')
        return time.monotonic()
    frame('advertise', channels=[{'id': 14, 'topic': STATE}, {'id': 15, 'topic': '/other'}])
    sub_id = client.subscribe(STATE, timeout_s=0.0)
    first = ws.sent[-1]
    for k, after_s in enumerate(RESUBSCRIBE_AFTER_S):
        at = refused(14)
        client.send_due_resubscriptions(at + after_s * 0.9)
        assert len(ws.sent) == 1 + k                 # not yet
        client.send_due_resubscriptions(at + after_s)
        assert ws.sent[-1] == first and len(ws.sent) == 2 + k
    assert client.resubscribed == [(14, sub_id)] * len(RESUBSCRIBE_AFTER_S)
    sent = len(ws.sent)
    at = refused(14)                                 # the tries are spent: the refusal stands
    refused(99)                                      # never advertised
    frame('status', level=2, message='Unknown channel ID: 15')   # advertised, not subscribed
    frame('status', level=1, message='Unknown channel ID: 14')   # a warning, not a refusal
    client.send_due_resubscriptions(at + 3600.0)
    assert len(ws.sent) == sent
    other = client.subscribe('/other', timeout_s=0.0)
    at = refused(15)
    frame('unadvertise', channelIds=[15])            # withdrawn before the try was due
    client.send_due_resubscriptions(at + 3600.0)
    assert len(ws.sent) == sent + 1 and ws.sent[-1]['subscriptions'][0]['id'] == other


def _ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True, timeout=30)


@pytest.fixture
def stand_in_host(tmp_path):
    """A network namespace with loopback and one end of a veth pair, whose other end lives
    in a second namespace of its own: an address other than loopback that no interface of
    this machine carries (nothing reaches the host's interfaces)."""
    suffix = f'{os.getpid()}_{time.monotonic_ns() % 100000}'
    host, peer = f'fmfc_fx_{suffix}', f'fmfc_fxp_{suffix}'
    try:
        _ip('netns', 'add', host)
        _ip('netns', 'add', peer)
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.fail(f'network namespaces are needed here (run as root): {exc}')
    try:
        _ip('link', 'add', 'fxa', 'netns', host, 'type', 'veth', 'peer', 'name', 'fxb',
            'netns', peer)
        _ip('-n', host, 'addr', 'add', '10.213.7.1/30', 'dev', 'fxa')
        _ip('-n', peer, 'addr', 'add', '10.213.7.2/30', 'dev', 'fxb')
        for ns, dev in ((host, 'fxa'), (peer, 'fxb'), (host, 'lo'), (peer, 'lo')):
            _ip('-n', ns, 'link', 'set', dev, 'up')
        yield host, '10.213.7.1'
    finally:
        subprocess.run(['ip', 'netns', 'delete', host], capture_output=True, timeout=30)
        subprocess.run(['ip', 'netns', 'delete', peer], capture_output=True, timeout=30)


@pytest.mark.parametrize('control', [False, True])
def test_off_loopback_the_bridge_is_read_only_unless_asked_and_then_says_so(
        ros_domain, tmp_path, stand_in_host, control):
    """The whole graph in a stand-in host, the bridge bound to its veth address (10.213.7.1,
    not loopback): read-only by default, and with --foxglove-control one warning line that
    names the address and what any client there may publish and set."""
    namespace, address = stand_in_host
    out = tmp_path / 'run'
    done = subprocess.run(['ip', 'netns', 'exec', namespace, sys.executable, '-m', 'fmfc_ros.cli',
                           'launch', '--out', str(out), '--json', '--no-bag', '--duration', '2',
                           '--foxglove', f'{address}:{free_port()}',
                           *(['--foxglove-control'] if control else [])],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:] + done.stdout[-3000:]
    log = (out / 'launch.log').read_text()
    warned = [line for line in log.splitlines() if 'may steer the flight' in line]
    read_only = [line for line in log.splitlines() if 'read-only: Foxglove clients may watch' in line]
    if control:
        assert len(warned) == 1 and not read_only, log[-3000:]
        assert f'ws://{address}:' in warned[0] and '/hummingbird/command/pose' in warned[0]
        assert '/hummingbird/position_controller' in warned[0]
    else:
        assert len(read_only) == 1 and not warned, log[-3000:]
        assert f'it serves {address}, not a loopback address' in read_only[0]
