"""StampedPairing (fmfc_ros/loops/pairing.py): a controller's odometry waits for its
partner input; newer samples queue behind one that waits within its time and are taken
in order; once the waiting one is overdue the newest replaces it and the queue. The
clock is the test's (the pairing's time.monotonic replaced)."""
from __future__ import annotations

import pytest

from fmfc_ros.loops import pairing as pairing_module
from fmfc_ros.loops.pairing import StampedPairing
from fmfc_ros.model.samples import OdometrySample

MS = 10_000_000        # one control period, ns


def odometry(k: int, z: float = 1.0) -> OdometrySample:
    return OdometrySample(k * MS, (0.0, 0.0, z), (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)


@pytest.fixture
def clock(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(pairing_module.time, 'monotonic', lambda: now[0])
    return now


def taken(pairing) -> list[tuple[int, bool]]:
    out = []
    while True:
        odom, overdue = pairing.take()
        if odom is None:
            return out
        out.append((odom.stamp_ns // MS, overdue))


def test_newer_samples_queue_behind_one_waiting_within_its_time(clock):
    ready = set()
    p = StampedPairing(lambda stamp: stamp // MS in ready, timeout_s=1.0)
    for k in (1, 2, 3):
        assert p.offer(odometry(k)) is None
        clock[0] += 0.1
    assert taken(p) == []                          # 1's partner is not in yet
    ready |= {1, 2}
    assert taken(p) == [(1, False), (2, False)]    # in order; 3 still waits
    ready.add(3)
    assert taken(p) == [(3, False)]


def test_an_overdue_sample_is_replaced_by_the_newest_and_the_wait_keeps_counting(clock):
    p = StampedPairing(lambda stamp: False, timeout_s=1.0)
    p.offer(odometry(1))
    clock[0] += 0.5
    p.offer(odometry(2))                           # queued: 1 waits within its time
    clock[0] += 0.6                                # 1 is overdue now
    p.offer(odometry(3))                           # the newest wins, 2 is dropped
    assert list(p.queued) == []
    assert taken(p) == [(3, True)]                 # the wait counted from 1's arrival


def test_a_queued_sample_waits_from_its_own_arrival(clock):
    ready = {1}
    p = StampedPairing(lambda stamp: stamp // MS in ready, timeout_s=1.0)
    p.offer(odometry(1))
    clock[0] += 0.25
    p.offer(odometry(2))
    clock[0] += 0.25
    assert taken(p) == [(1, False)]                # 2 has waited 0.25 s of its 1 s
    clock[0] += 0.5
    assert taken(p) == []                          # 0.75 s
    clock[0] += 0.25
    assert taken(p) == [(2, True)]                 # 1 s since it arrived


def test_repeats_are_ignored_and_older_samples_refused_while_samples_queue(clock):
    p = StampedPairing(lambda stamp: False, timeout_s=1.0)
    for k in (1, 2, 3):
        p.offer(odometry(k))
    assert p.offer(odometry(2)) is None and p.offer(odometry(1)) is None   # exact repeats
    assert 'not after the pending one' in p.offer(odometry(2, z=2.0))
    assert [q.stamp_ns // MS for q, _ in p.queued] == [2, 3]
