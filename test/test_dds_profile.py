"""Every participant of the package takes config/fastdds.xml (2 s lease, 0.1 s heartbeat)
unless the user named a profile file: the nodes fmfc launch starts, a node started on its
own, and fmfc bag play (whose end waits for its readers' acknowledgements: with Fast DDS's
3 s heartbeat each standalone play waited up to 3 s more)."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import pytest
import rclpy

from fmfc_ros.bag.writer import BagWriter, TopicInfo
from fmfc_ros.dds_profile import PROFILE_VARIABLES, with_package_profile
from fmfc_ros.launcher import launch_environment
from fmfc_ros.paramfile import config_dir

PACKAGE_PROFILE = str(config_dir() / 'fastdds.xml')


def test_the_package_profile_is_named_only_where_the_user_named_none():
    assert with_package_profile({}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': PACKAGE_PROFILE}
    for name in PROFILE_VARIABLES:
        assert with_package_profile({name: '/mine.xml'}) == {name: '/mine.xml'}
    # An empty variable names no file (Fast DDS ignores it): the package's is used.
    assert with_package_profile({'FASTDDS_DEFAULT_PROFILES_FILE': ''})[
        'FASTRTPS_DEFAULT_PROFILES_FILE'] == PACKAGE_PROFILE


def test_the_package_profile_sets_the_lease_and_the_heartbeat():
    ns = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(PACKAGE_PROFILE).getroot()
    lease = root.find('.//p:discovery_config/p:leaseDuration', ns)
    heartbeat = root.find('.//p:data_writer/p:times/p:heartbeatPeriod', ns)
    assert (lease.find('p:sec', ns).text, lease.find('p:nanosec', ns).text) == ('2', '0')
    assert (heartbeat.find('p:sec', ns).text, heartbeat.find('p:nanosec', ns).text) == \
        ('0', '100000000')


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
    from fmfc_ros.nodes import base
    monkeypatch.setattr(base.rclpy, 'init', _seen_at_init)
    with pytest.raises(InitSeen) as seen:
        base.run_node(lambda: None, ['trajectory_generator'])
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
