"""Every participant of the package takes config/fastdds.xml (2 s lease, 0.1 s heartbeat,
UDP-only locators) unless the user named a profile file: the nodes fmfc launch starts, a
node started on its own, and fmfc bag play (whose end waits for its readers'
acknowledgements: with Fast DDS's 3 s heartbeat each standalone play waited up to 3 s
more)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import pytest
import rclpy

from fmfc_ros.bag.writer import BagWriter, TopicInfo
from fmfc_ros.runtime.dds_profile import PROFILE_VARIABLES, with_package_profile
from fmfc_ros.runtime.launcher import launch_environment
from fmfc_ros.params.files import config_dir

PACKAGE_PROFILE = str(config_dir() / 'fastdds.xml')


def test_the_package_profile_is_named_only_where_the_user_named_none():
    assert with_package_profile({}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': PACKAGE_PROFILE}
    for name in PROFILE_VARIABLES:
        assert with_package_profile({name: '/mine.xml'}) == {name: '/mine.xml'}
    # An empty variable names no file (Fast DDS ignores it): the package's is used.
    assert with_package_profile({'FASTDDS_DEFAULT_PROFILES_FILE': ''})[
        'FASTRTPS_DEFAULT_PROFILES_FILE'] == PACKAGE_PROFILE


def test_the_package_profile_sets_the_lease_the_heartbeat_and_udp_only_locators():
    ns = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(PACKAGE_PROFILE).getroot()
    lease = root.find('.//p:discovery_config/p:leaseDuration', ns)
    heartbeat = root.find('.//p:data_writer/p:times/p:heartbeatPeriod', ns)
    assert (lease.find('p:sec', ns).text, lease.find('p:nanosec', ns).text) == ('2', '0')
    assert (heartbeat.find('p:sec', ns).text, heartbeat.find('p:nanosec', ns).text) == \
        ('0', '100000000')
    for where in ('p:builtin/p:metatrafficUnicastLocatorList', 'p:defaultUnicastLocatorList'):
        locators = root.findall(f'.//p:participant/p:rtps/{where}/p:locator', ns)
        assert [[child.tag.split('}')[1] for child in locator] for locator in locators] == \
            [['udpv4']], where


# Creates a participant and prints the names of its process's threads: Fast DDS 2.14 names
# a transport's receive thread after it and its port (dds.udp.7410, dds.shm.7411).
THREAD_NAMES = textwrap.dedent('''
    import time
    import rclpy
    from fmfc_ros.runtime.fork import thread_names
    rclpy.init()
    node = rclpy.create_node('thread_names')
    time.sleep(0.5)
    print('\\n'.join(thread_names()))
    rclpy.shutdown()
''')


def receive_threads(env) -> dict[str, int]:
    """How many receive threads each transport of a fresh participant runs ('udp', 'shm')."""
    names = subprocess.run([sys.executable, '-c', THREAD_NAMES], env=env, capture_output=True,
                           text=True, timeout=120, check=True).stdout.split()
    counts = {'udp': 0, 'shm': 0}
    for name in names:
        if found := re.fullmatch(r'dds\.(udp|shm)\.\d+', name):
            counts[found.group(1)] += 1
    return counts


@pytest.mark.dds
def test_a_participant_with_the_package_profile_listens_on_no_shared_memory_port(ros_domain):
    """Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps gives a participant a
    shared-memory port (the default, shown by the participant without the profile); one of
    a SIGKILLed process can be left locked, and every sender to it then stalls. With the
    package's profile a participant listens over UDP only."""
    env = {k: v for k, v in os.environ.items() if k not in PROFILE_VARIABLES}
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    without = receive_threads(env)
    assert without['shm'] >= 1 and without['udp'] >= 1, without
    with_profile = receive_threads(with_package_profile(dict(env)))
    assert with_profile['shm'] == 0 and with_profile['udp'] >= 1, with_profile


@pytest.fixture
def no_profile(monkeypatch):
    """Neither variable set; whatever the code under test sets is undone afterwards
    (setenv first, so that monkeypatch restores the variable's state before the test)."""
    for name in PROFILE_VARIABLES:
        monkeypatch.setenv(name, 'placeholder')
        monkeypatch.delenv(name)


class InitSeen(Exception):
    """Raised by the stand-in for rclpy.init, with the profile the process named then."""


def _seen_at_init(*args, **kwargs):
    raise InitSeen(os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'))


def test_launched_nodes_get_the_package_profile(no_profile):
    assert launch_environment()['FASTRTPS_DEFAULT_PROFILES_FILE'] == PACKAGE_PROFILE


def test_a_node_started_on_its_own_names_it_before_rclpy_init(no_profile, monkeypatch):
    from fmfc_ros.runtime import process
    monkeypatch.setattr(rclpy, 'init', _seen_at_init)
    with pytest.raises(InitSeen) as seen:
        process.run_node(lambda: None, ['trajectory_generator'])
    assert seen.value.args == (PACKAGE_PROFILE,)


def test_bag_play_names_it_before_rclpy_init(no_profile, monkeypatch, tmp_path):
    from fmfc_ros import cli
    writer = BagWriter(tmp_path / 'bag')
    writer.write(writer.add_topic(TopicInfo('/clock', 'rosgraph_msgs/msg/Clock')), 0,
                 b'\x00\x01\x00\x00' + bytes(8))
    writer.close()
    monkeypatch.setattr(rclpy, 'init', _seen_at_init)
    with pytest.raises(InitSeen) as seen:
        cli.main(['bag', 'play', str(tmp_path / 'bag')])
    assert seen.value.args == (PACKAGE_PROFILE,)
