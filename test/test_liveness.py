"""The lockstep simulator's liveness rule: a participant is gone only when every check of
``lockstep.absent_for_s`` missed it (fmfc_ros/runtime/liveness.py), so a live node that a loaded
machine starved past its DDS lease for a moment does not stop the run, and a dead one
still does.

The watch on its own, then the simulator node's lockstep coordinator built in this process
(it never spins: its executor wait and its graph query are replaced, so the test decides what each check
sees). The killed-controller graph tests (test_failsafe_graph) cover the real lease.
"""
from __future__ import annotations

import time
import types

import pytest
import rclpy

from fmfc_ros.runtime.liveness import AbsenceWatch

PARTICIPANTS = ['trajectory_generator', 'position_controller', 'attitude_controller',
                'metrics_recorder']


def test_a_name_is_gone_only_after_every_check_of_the_span_missed_it():
    watch = AbsenceWatch(3.0)
    assert watch.gone(['b'], 10.0) == []
    assert watch.gone(['a', 'b'], 11.0) == []
    assert watch.gone(['a', 'b'], 12.99) == []
    assert watch.gone(['a', 'b'], 13.0) == ['b']        # missing since 10.0
    assert watch.gone(['a'], 14.0) == ['a']             # since 11.0; b was seen again
    assert watch.gone(['a', 'b'], 16.5) == ['a']        # b's count started anew at 16.5
    assert watch.gone(['b', 'a'], 19.5) == ['b', 'a']   # in the order given
    assert watch.gone([], 20.0) == []


def test_a_name_seen_once_in_between_starts_its_count_again():
    watch = AbsenceWatch(1.0)
    for now in (0.0, 0.5, 0.9):
        assert watch.gone(['x'], now) == []
    assert watch.gone([], 0.95) == []
    assert watch.gone(['x'], 1.5) == []
    assert watch.gone(['x'], 2.49) == []
    assert watch.gone(['x'], 2.5) == ['x']


@pytest.mark.parametrize('span', [0.0, -1.0, float('nan')])
def test_a_span_that_is_not_positive_is_refused(span):
    with pytest.raises(ValueError, match='absent_for_s must be > 0 s'):
        AbsenceWatch(span)


@pytest.fixture
def sim(ros_domain, monkeypatch):
    """A simulator node whose graph query shows what ``shown`` holds, call by call."""
    from fmfc_ros.nodes.sim import SimNode
    rclpy.init(args=['--ros-args', '-p',
                     f'lockstep.participants:=[{",".join(PARTICIPANTS)}]'],
               domain_id=ros_domain)
    node = SimNode()
    node.params = node.parameter_values()
    node.shown = []         # one list of node names per graph query; the last one repeats
    node.queries = 0

    def names_and_namespaces():
        seen = node.shown[min(node.queries, len(node.shown) - 1)]
        node.queries += 1
        return [(name, '/') for name in seen]
    monkeypatch.setattr(node, 'get_node_names_and_namespaces', names_and_namespaces)
    node.resent = []
    monkeypatch.setattr(node.odometry_publisher, 'publish', node.resent.append)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()


def _wait_for_command(sim, stamp: int, arrived):
    return sim.lockstep.wait_for_command(stamp, arrived, sim._resend_odometry)


def test_a_live_node_missing_from_one_check_does_not_stop_the_run(sim, monkeypatch):
    """One query misses position_controller (its lease ran out under load, it is back at
    its next announcement); the command then comes: the wait succeeds."""
    from fmfc_ros.runtime.executor import Spinner
    sim.shown = [[n for n in PARTICIPANTS if n != 'position_controller'], PARTICIPANTS]
    waits = []

    def executor_wait(self, done, timeout_s):
        waits.append(timeout_s)
        return len(waits) > 3        # the command arrives at the fourth wait
    monkeypatch.setattr(Spinner, 'spin_until', executor_wait)
    assert _wait_for_command(sim, 0, lambda: len(waits) > 3)
    assert sim.queries == 3          # a check after each empty wait
    assert sim.stats['command_timeouts'] == 0


def test_a_node_missing_from_every_check_for_the_span_stops_the_run_naming_it(sim, monkeypatch):
    from fmfc_ros.runtime import lockstep
    from fmfc_ros.runtime.executor import Spinner
    from fmfc_ros.runtime.process import NodeFailure
    sim.shown = [[n for n in PARTICIPANTS if n != 'position_controller']]
    span_s = sim.params['lockstep.absent_for_s']
    assert 0.0 < span_s < sim.params['lockstep.command_timeout_s']

    # The coordinator's clock is the test's: each executor wait moves it on by its timeout.
    clock = {'s': 1000.0}
    fake_time = types.SimpleNamespace(
        monotonic=lambda: clock['s'], monotonic_ns=lambda: int(clock['s'] * 1e9),
        perf_counter_ns=time.perf_counter_ns)
    monkeypatch.setattr(lockstep, 'time', fake_time)

    def executor_wait(self, done, timeout_s):
        clock['s'] += timeout_s
        return False                 # the command never comes
    monkeypatch.setattr(Spinner, 'spin_until', executor_wait)
    sim._publish_odometry()          # t = 0's, as the loop sends it before the wait
    with pytest.raises(NodeFailure) as failure:
        _wait_for_command(sim, 1_250_000_000, lambda: False)
    assert str(failure.value) == (f'no motor command for t = 1.250 s: node(s) gone from the '
                                  f'graph for {span_s:g} s: position_controller')
    # Named at the first check a whole span after the first that missed it (one check
    # interval in), and the odometry went out again meanwhile (every resend_after_s).
    check_s = min(sim.params['lockstep.liveness_check_s'], sim.params['lockstep.resend_after_s'])
    assert clock['s'] - 1000.0 == pytest.approx(check_s + span_s)
    assert sim.queries >= 2 and len(sim.resent) >= 2
    assert sim.stats['command_timeouts'] == 1
