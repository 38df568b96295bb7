"""The DDS fixture: processes on this test's domain hear each other, other domains do not."""
import os
import subprocess
import sys
import textwrap

import pytest

from conftest import next_domain_id

LISTENER = textwrap.dedent('''
    import sys, time
    import rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('listener')
    heard = []
    node.create_subscription(String, 'chatter', lambda m: heard.append(m.data), 10)
    pub = node.create_publisher(String, 'chatter', 10)
    deadline = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < deadline and not heard:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('heard:' + ','.join(heard))
''')

TALKER = textwrap.dedent('''
    import sys, time
    import rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('talker')
    pub = node.create_publisher(String, 'chatter', 10)
    deadline = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < deadline:
        pub.publish(String(data='hello'))
        rclpy.spin_once(node, timeout_sec=0.05)
''')


@pytest.mark.dds
def test_same_domain_hears_and_other_domain_does_not(ros_domain):
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    other = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    talker = subprocess.Popen([sys.executable, '-c', TALKER, '12'])
    try:
        same = subprocess.run([sys.executable, '-c', LISTENER, '10'], capture_output=True,
                              text=True, timeout=30)
        apart = subprocess.run([sys.executable, '-c', LISTENER, '3'], capture_output=True,
                               text=True, timeout=30, env=other)
    finally:
        talker.terminate()
        talker.wait(timeout=10)
    assert 'heard:hello' in same.stdout, same.stderr
    assert apart.stdout.strip() == 'heard:', apart.stdout


def test_the_entry_script_keeps_a_chosen_discovery_range_and_defaults_to_localhost(monkeypatch):
    from fmfc_ros.launcher import launch_environment
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    assert launch_environment(7)['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert launch_environment(7)['ROS_DOMAIN_ID'] == '7'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    assert launch_environment(None)['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


@pytest.mark.dds
def test_two_graphs_at_once_on_their_own_domains_do_not_hear_each_other(ros_domain, tmp_path):
    """Same namespace, same topics, different controllers, run together: each gives the
    engine's numbers for its own controller, which crosstalk would make impossible."""
    import json

    from fmfc_ros.engine import RunSpec, simulate
    from graph_helpers import launch_command
    runs = {}
    for controller in ('fipd', 'ipd'):
        cmd = launch_command(tmp_path / controller, '--controller', controller, '--duration', '12',
                             '--domain-id', str(next_domain_id()))
        runs[controller] = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                            text=True)
    reports = {}
    for controller, proc in runs.items():
        out, err = proc.communicate(timeout=400)
        assert proc.returncode == 0, err[-3000:]
        reports[controller] = json.loads(out.strip().splitlines()[-1])
    for controller, report in reports.items():
        engine = simulate(RunSpec(controller=controller, duration_s=12.0)).summary().as_dict()
        assert report['samples'] == engine['samples'] == 1200
        assert report['ise'] == engine['ise'] and report['isci'] == engine['isci']
    assert reports['fipd']['ise'] != reports['ipd']['ise']


def test_a_reserved_domain_is_never_handed_out_twice_while_held(tmp_path, monkeypatch):
    """Lock files: held ids are skipped, in this process and in another one; a
    process-wide id (benchmarks) stays the same and stays reserved."""
    from fmfc_ros import domains
    monkeypatch.setenv('FMFC_DOMAIN_LOCK_DIR', str(tmp_path))
    monkeypatch.setattr(domains, '_process_reservation', None)
    first = domains.process_domain_id()
    assert domains.process_domain_id() == first
    held = [domains.reserve_domain() for _ in range(5)]
    ids = [r.domain_id for r in held]
    assert first not in ids and len(set(ids)) == 5
    other = subprocess.run([sys.executable, '-c', 'from fmfc_ros.domains import reserve_domain; '
                            'print(reserve_domain().domain_id)'], capture_output=True,
                           text=True, check=True, env=dict(os.environ)).stdout
    assert int(other) not in ids + [first]
    held[0].release()
    again = domains.reserve_domain()
    assert again.domain_id not in ids[1:] + [first]
