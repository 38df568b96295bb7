"""Test-wide set-up: the ament prefix, and DDS kept on loopback with one domain per test."""
import os
import sys

import pytest
from hypothesis import settings

# Hypothesis draws the same examples on every run and machine (CI reproduces a failure
# from its seed-free log), and has no deadline: a timing is never a test assertion.
settings.register_profile('fmfc', derandomize=True, deadline=None, print_blob=True)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'fmfc'))

# The venv is an ament prefix (share/<pkg>/...); ament_index_python needs to be told.
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
# Every process a test starts inherits these: DDS discovery never leaves this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


# The modules that take longest, longest first (with `pytest -n 2` the workers take
# modules in this order), so that none of them is left running alone at the end: every
# module of 10 s or more in a two-worker run of 2026-12-22, by its wall time then. Order
# only: no test depends on it.
LONGEST_FIRST = ('test_graph.py', 'test_bag_play.py', 'test_failsafe_graph.py',
                 'test_clean_stop.py', 'test_bags.py', 'test_foxglove.py',
                 'test_bag_replay.py', 'test_distributed.py', 'test_cli_fuzz.py', 'test_report.py', 'test_reproduction.py',
                 'test_plugins.py', 'test_external_reference.py', 'test_control_loop.py',
                 'test_fuzzy.py', 'test_soak.py', 'test_cdr.py', 'test_bad_config.py',
                 'test_documents.py', 'test_cli_simulate.py', 'test_dds_isolation.py',
                 'test_simulator_contract.py')


def pytest_collection_modifyitems(items):
    def rank(item) -> int:
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)
    items.sort(key=rank)    # stable: the order inside a module stays


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A ROS_DOMAIN_ID reserved for this test (and the processes it starts) on this
    machine (fmfc_ros.runtime.domains: a lock file, so concurrent sessions never share one),
    localhost only."""
    from fmfc_ros.runtime import shm_ports
    from fmfc_ros.runtime.domains import reserve_domain
    # The peers a test starts (foreign nodes, as a user's) do not clean up after a killed
    # process; the test does it for them (fmfc_ros/runtime/shm_ports.py).
    shm_ports.heal('test')
    reservation = reserve_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(reservation.domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        yield reservation.domain_id
    finally:
        reservation.release()


def next_domain_id() -> int:
    """A domain id reserved until the test session ends (module-scoped fixtures)."""
    from fmfc_ros.runtime.domains import reserve_domain
    reservation = reserve_domain()
    _held.append(reservation)
    return reservation.domain_id


_held = []


def pytest_terminal_summary(terminalreporter):
    """How many generated command lines test_cli_fuzz.py tried (its tests record them as
    the property ``fuzz_inputs``, which pytest-xdist carries back from its workers)."""
    reports = terminalreporter.stats.get('passed', []) + terminalreporter.stats.get('failed', [])
    counts = [value for report in reports if getattr(report, 'when', '') == 'call'
              for name, value in getattr(report, 'user_properties', ()) if name == 'fuzz_inputs']
    if counts:
        terminalreporter.write_line(f'test_cli_fuzz: {sum(counts)} generated command lines '
                                    f'tried over {len(counts)} commands')
