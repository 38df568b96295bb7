"""The bag holds every publisher, late ones too (docs/bags.md): a default-QoS (volatile)
publisher that joins a running graph on a topic whose publishers so far were all
transient-local is recorded from its first matched message, as is a best-effort one on a
new topic, the simulator's own messages are recorded once each, and `fmfc bag info`
lists every publisher of every topic with its node and QoS. The newcomer is a separate
plain rclpy process, as a user's node would be."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time

import pytest

from graph_helpers import launch_command

pytestmark = pytest.mark.dds
NS = '/hummingbird'
SENT = 200

NEWCOMER = textwrap.dedent(f'''
    import time
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('newcomer')
    odometry = node.create_publisher(Odometry, '{NS}/odometry_sensor1/odometry', 10)
    status = node.create_publisher(String, '{NS}/newcomer_status', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    # Before: the two controllers' inputs match it. The recorder's subscription, once it
    # has seen this publisher, makes three.
    deadline = time.monotonic() + 60.0
    while odometry.get_subscription_count() < 3 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('matched', odometry.get_subscription_count(), flush=True)
    for i in range({SENT}):
        msg = Odometry()
        msg.header.frame_id = f'newcomer_{{i}}'
        odometry.publish(msg)
        status.publish(String(data=f'status {{i}}'))
        rclpy.spin_once(node, timeout_sec=0.01)
    time.sleep(1.0)
    print('sent', flush=True)
''')


def test_a_late_volatile_publisher_is_recorded_and_listed(ros_domain, tmp_path):
    out = tmp_path / 'run'
    graph = subprocess.Popen(launch_command(out, '--mode', 'realtime', '--trajectory', 'hover',
                                            '--duration', '14'),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Join once the run is under way: the recorder has subscribed the odometry
        # transient-local, as the simulator (its only publisher) offers.
        # (A graph that never gets there ends at the test's own time limit.)
        while not (out / 'launch.log').is_file() or 'participants ready' not in (
                out / 'launch.log').read_text():
            if graph.poll() is not None:
                pytest.fail(f'the graph ended before its run started: {graph.stderr.read()[-2000:]}')
            time.sleep(0.2)
        time.sleep(2.0)
        newcomer = subprocess.run([sys.executable, '-c', NEWCOMER], capture_output=True,
                                  text=True, timeout=120)
        assert newcomer.returncode == 0, newcomer.stderr
        assert newcomer.stdout.split()[:2] == ['matched', '3'], newcomer.stdout
    finally:
        stdout, stderr = graph.communicate(timeout=300)
    assert graph.returncode == 0, stderr
    report = json.loads(stdout.strip().splitlines()[-1])
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    frames, status, ours = [], [], []
    with AnyReader([Path(report['bag'])]) as reader:
        for connection, _, raw in reader.messages():
            if connection.topic == f'{NS}/odometry_sensor1/odometry':
                msg = reader.deserialize(raw, connection.msgtype)
                if msg.header.frame_id.startswith('newcomer_'):
                    frames.append(msg.header.frame_id)
                else:
                    ours.append((msg.header.stamp.sec, msg.header.stamp.nanosec))
            elif connection.topic == f'{NS}/newcomer_status':
                status.append(reader.deserialize(raw, connection.msgtype).data)
    # Every message of the newcomer's, once, in order; the simulator's, once each.
    assert frames == [f'newcomer_{i}' for i in range(SENT)]
    stats = json.loads((out / 'sim_stats.json').read_text())
    assert len(set(ours)) == stats['published'][f'{NS}/odometry_sensor1/odometry']
    # At most one repeat: the simulator's latched publisher sends its last sample again
    # when the recorder's new subscription matches it (docs/graph.md, "QoS"), a message
    # it sent twice; the copies the two subscriptions both receive are recorded once.
    assert len(ours) - len(set(ours)) <= 1
    assert len(status) == len(set(status)) and len(status) >= SENT * 0.9   # best effort
    info = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'info', report['bag'],
                           '--json'], capture_output=True, text=True, timeout=120)
    publishers = json.loads(info.stdout)['publishers']
    odometry = {p['node']: p['qos'] for p in publishers[f'{NS}/odometry_sensor1/odometry']}
    assert f'{NS}/sim_node' in odometry, publishers
    assert odometry[f'{NS}/sim_node']['durability'] == 'transient_local'
    assert odometry['/newcomer']['durability'] == 'volatile'
    assert odometry['/newcomer']['reliability'] == 'reliable'
    assert publishers[f'{NS}/newcomer_status'][0]['qos']['reliability'] == 'best_effort'
    text = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'info', report['bag']],
                          capture_output=True, text=True, timeout=120).stdout
    assert '/newcomer: reliable, volatile' in text and f'{NS}/sim_node: reliable, transient_local' in text
