"""Test-wide set-up: the ament prefix, and DDS kept on loopback with one domain per test."""
import itertools
import os
import sys

import pytest

# The venv is an ament prefix (share/<pkg>/...); ament_index_python needs to be told.
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
# Every process a test starts inherits these: DDS discovery never leaves this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)

# Domain ids 1..200 (Fast DDS port formulas allow up to 232). Spread by process id so
# that concurrent test sessions on one machine rarely meet; each test takes the next id.
_DOMAIN_BASE = (os.getpid() * 37) % 200
_domain_counter = itertools.count()


def next_domain_id() -> int:
    return 1 + (_DOMAIN_BASE + next(_domain_counter)) % 200


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A fresh ROS_DOMAIN_ID for this test (and the processes it starts), localhost only."""
    domain = next_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domain
