"""A graph across two hosts (docs/distributed.md): the simulator and the recorder on host a,
the trajectory generator and both controllers on host b, each a network namespace of its
own joined to the other by a veth pair (test/two_hosts.py), discovering each other by
static peers as two machines would.

- Lockstep over the link flies the one-host numbers bit for bit (the in-process engine's,
  which test_graph.py shows a one-host launch gives).
- Real time, the link cut for 2 s while the vehicle hovers at the square's second corner:
  the simulator and the recorder fly on, the bag on the simulator's host loses none of the
  simulator's messages and shows the gap in the controllers' commands, the controllers
  see the gap when the link returns (their sim time stood still: /clock comes over the
  link) and resume, and the tracking error returns to its level before the cut.

Where namespaces cannot be made (not root, no ``ip netns``) the tests skip saying why.
"""
import json
import re
from pathlib import Path
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.engine.flight import simulate
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.messages.types import decoded
from fmfc_ros.messages.wire import from_time
from fmfc_ros.offline.analysis import time_series
from two_hosts import (ADDRESSES, PREFIX_LENGTH, REPO, TwoHosts, cannot_run, stop,
                       wait_for_simulator)

WHY_NOT = cannot_run()
#: The flights need two network namespaces: where they cannot be made, they skip saying why.
needs_two_hosts = pytest.mark.skipif(WHY_NOT is not None, reason=WHY_NOT or '')

#: The real-time flight: the square up to its second corner's hover (20-25 s: the
#: vehicle holds (2, 2, 2) m), the link cut at CUT_AT_S for CUT_S.
REALTIME_DURATION_S = 25.0
CUT_AT_S = 20.3
CUT_S = 2.0
#: After the link is back, the error settles this long before it is compared.
SETTLE_S = 1.5
#: A plain rclpy node on host a: exits printing 'reached' once /clock has reached
#: argv[1] s (or 'timeout' after argv[2] s of wall time), so that the test cuts the link
#: at a sim time, whatever the start-up took.
CLOCK_WATCH = textwrap.dedent('''
    import sys, time
    import rclpy
    from rosgraph_msgs.msg import Clock
    rclpy.init()
    node = rclpy.create_node('clock_watch')
    at_ns = int(float(sys.argv[1]) * 1e9)
    latest = [0]
    node.create_subscription(Clock, '/clock',
                             lambda m: latest.__setitem__(0, m.clock.sec * 10**9 + m.clock.nanosec), 10)
    deadline = time.monotonic() + float(sys.argv[2])
    while time.monotonic() < deadline and latest[0] < at_ns:
        rclpy.spin_once(node, timeout_sec=0.01)
    print('reached' if latest[0] >= at_ns else 'timeout', flush=True)
''')


@pytest.fixture
def hosts(ros_domain):
    with TwoHosts(f'd{ros_domain}') as pair:
        yield pair


def _fly(hosts, domain, tmp_path, *args, during=None, timeout_s=300.0):
    """Host a's share started first, host b's once host a's simulator is up
    (docs/distributed.md, "Discovery": a
    plain rclpy process on host b started well before any on host a never found it, the
    other way round always did); ``during(hosts, env)`` runs while they fly. Host a's JSON
    report, and both hosts' output directories (host b stopped by SIGINT once host a is
    done, as a user would)."""
    env = hosts.environment(domain)
    out_a, out_b = tmp_path / 'host_a', tmp_path / 'host_b'
    a = subprocess.Popen(hosts.launch('a', out_a, '--json', *args), env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_simulator(out_a, a)
        b = subprocess.Popen(hosts.launch('b', out_b, *args), env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        try:
            if during is not None:
                during(hosts, env)
            stdout, stderr = a.communicate(timeout=timeout_s)
        finally:
            code_b = stop(b)
    finally:
        stop(a)
    b_out, b_err = b.communicate()
    assert a.returncode == 0, f'host a: exit {a.returncode}\n{stderr[-3000:]}'
    assert code_b == 0, f'host b: exit {code_b}\n{b_err[-3000:]}'
    assert 'stopped; outputs in' in b_err, b_err[-3000:]
    return json.loads(stdout.strip().splitlines()[-1]), out_a, out_b


@needs_two_hosts
def test_lockstep_across_the_link_gives_the_one_host_numbers_bit_for_bit(hosts, ros_domain,
                                                                        tmp_path):
    duration_s = 15.0     # take-off and the first leg
    report, out_a, _ = _fly(hosts, ros_domain, tmp_path, '--duration', f'{duration_s:g}')
    engine = simulate(RunSpec(duration_s=duration_s)).summary().as_dict()
    assert report['samples'] == engine['samples'] == round(duration_s * 100)
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    assert report['max_abs_error_m'] == engine['max_abs_error_m']
    stats = json.loads((out_a / 'sim_stats.json').read_text())
    assert stats['steps'] == round(duration_s * 100) and stats['command_timeouts'] == 0
    assert report['dropped'] == {}


def _cut_the_link_at_sim_time(hosts, env):
    watch = subprocess.Popen(hosts.command('a', sys.executable, '-c', CLOCK_WATCH, str(CUT_AT_S),
                                           '240'), env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        said = watch.stdout.readline().strip()    # at once: not after its DDS teardown
        if said == 'reached':
            down = hosts.set_link(False)
            time.sleep(max(0.0, CUT_S - (time.monotonic() - down)))
            hosts.set_link(True)
    finally:
        stop(watch)
    assert said == 'reached', said + watch.stderr.read()[-2000:]


def _stamps(bag, topic):
    """The stamps (ns) of ``topic``'s messages in the bag, in the order recorded."""
    with BagReader(bag) as reader:
        return np.array([from_time(msg.clock if topic == '/clock' else msg.header.stamp)
                         for _, _, msg in decoded(reader, {topic})])


@needs_two_hosts
def test_a_2_s_link_cut_in_real_time_is_survived_and_tracking_resumes(hosts, ros_domain,
                                                                     tmp_path):
    report, out_a, out_b = _fly(hosts, ros_domain, tmp_path, '--mode', 'realtime',
                                '--duration', f'{REALTIME_DURATION_S:g}',
                                during=_cut_the_link_at_sim_time)
    steps = round(REALTIME_DURATION_S * 100)
    # The simulator and the recorder flew on: the whole flight, nothing dropped.
    assert report['end_reason'] is None and report['sim_s'] == REALTIME_DURATION_S
    assert report['dropped'] == {}
    stats = json.loads((out_a / 'sim_stats.json').read_text())
    odometry = '/hummingbird/odometry_sensor1/odometry'
    assert stats['steps'] == stats['published'][odometry] == steps
    # Every instant of each of the simulator's topics is in the bag on its host (a latched
    # topic's last sample comes again whenever a reader matches: counted once), its
    # odometry every 10 ms across the cut.
    bag = out_a / 'bag'
    for topic, published in stats['published'].items():
        stamps = np.unique(_stamps(bag, topic))
        assert len(stamps) == published, (topic, len(stamps), published)
        assert set(np.diff(stamps)) == {10_000_000}, topic
    commands = _stamps(bag, '/hummingbird/command/motor_speed') / 1e9
    gaps = np.diff(commands)
    k = int(np.argmax(gaps))
    cut_from_s, back_at_s = commands[k], commands[k + 1]
    assert gaps[k] >= 0.75 * CUT_S and cut_from_s >= CUT_AT_S - 0.02, (cut_from_s, back_at_s)
    assert np.all(np.delete(gaps, k) < 0.5 * CUT_S)   # the cut was the only gap
    # During the cut the controllers' sim time stood still (/clock comes over the link):
    # neither failsafe flew it. When the link returned, a controller whose clock moved on
    # before its inputs did saw them stale by the cut and engaged its failsafe, to let it
    # go at the next fresh input (which comes first is DDS's matching order again): every
    # engagement at the cut's start and let go once the link was back, none left on.
    log_b = (out_b / 'launch.log').read_text()
    engaged_at = {'position_controller': r'odometry stale: none since t = ([0-9.]+) s',
                  'attitude_controller': r'(?:odometry stale: none since t = |attitude/thrust '
                                         r'command stale: the last is for t = )([0-9.]+) s'}
    let_go_at = {'position_controller': r'odometry back at t = ([0-9.]+) s',
                 'attitude_controller': r'attitude/thrust command and odometry fresh at t = '
                                        r'([0-9.]+) s'}
    for node in engaged_at:
        mine = [line for line in log_b.splitlines() if line.startswith(f'[{node}] ')]
        engaged = [float(m.group(1)) for line in mine if (m := re.search(engaged_at[node], line))]
        let_go = [float(m.group(1)) for line in mine if (m := re.search(let_go_at[node], line))]
        assert len(engaged) == len(let_go) <= 1, (node, mine[-10:])
        assert all(abs(t - cut_from_s) < 0.05 for t in engaged), (node, engaged, cut_from_s)
        assert all(t >= back_at_s - 0.05 for t in let_go), (node, let_go, back_at_s)
    # Tracking resumed: the error after the link is back (and settled) within twice its
    # largest value over the same span before the cut, at the same corner.
    series = time_series(BagReader(bag))
    t = series['t_s']
    error = np.sqrt(sum((series[f'{a}_m'] - series[f'{a}_ref_m']) ** 2 for a in 'xyz'))
    span_s = REALTIME_DURATION_S - back_at_s - SETTLE_S
    before = error[(t >= cut_from_s - span_s) & (t < cut_from_s)]
    after = error[t >= back_at_s + SETTLE_S]
    assert len(after) >= 50 and len(before) >= 50, (cut_from_s, back_at_s)
    assert after.max() <= 2.0 * before.max(), (after.max(), before.max())


def test_the_document_gives_the_commands_the_test_runs():
    """docs/distributed.md's "The commands the test runs" are this module's and
    test/two_hosts.py's, and its figures name the flight this test makes."""
    doc = (REPO / 'docs' / 'distributed.md').read_text()
    hosts = TwoHosts('<tag>')
    (a, b), (dev_a, dev_b) = hosts.namespaces.values(), hosts.devices.values()
    env = hosts.environment(0)
    lines = [f'ip netns add {a}', f'ip netns add {b}',
             f'ip -n {a} link add {dev_a} type veth peer name {dev_b} netns {b}',
             *(f'ip -n {hosts.namespaces[h]} addr add {ADDRESSES[h]}/{PREFIX_LENGTH} dev '
               f'{hosts.devices[h]}' for h in ADDRESSES),
             f"ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']} "
             f"ROS_STATIC_PEERS='{env['ROS_STATIC_PEERS']}'"]
    for host, extra in (('a', ('--json',)), ('b', ())):
        command = hosts.launch(host, Path(f'<tmp>/host_{host}'), *extra)
        lines.append(f'ip netns exec {hosts.namespaces[host]} python -m fmfc_ros.cli '
                     + ' '.join(command[command.index('launch'):]))
    lines += [f'ip -n {a} link set {dev_a} down', f'reach {CUT_AT_S:g} s',
              f'real-time case flies {REALTIME_DURATION_S:g} s', f'{CUT_S:g} s later']
    missing = [line for line in lines if line not in doc]
    assert not missing, missing
