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
