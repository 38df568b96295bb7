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
    from fmfc_ros.runtime.launcher import launch_environment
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

    from fmfc_ros.graph.run_spec import RunSpec

    from fmfc_ros.engine.flight import simulate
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
    from fmfc_ros.runtime import domains
    monkeypatch.setenv('FMFC_DOMAIN_LOCK_DIR', str(tmp_path))
    monkeypatch.setattr(domains, '_process_reservation', None)
    first = domains.process_domain_id()
    assert domains.process_domain_id() == first
    held = [domains.reserve_domain() for _ in range(5)]
    ids = [r.domain_id for r in held]
    assert first not in ids and len(set(ids)) == 5
    other = subprocess.run([sys.executable, '-c', 'from fmfc_ros.runtime.domains import reserve_domain; '
                            'print(reserve_domain().domain_id)'], capture_output=True,
                           text=True, check=True, env=dict(os.environ)).stdout
    assert int(other) not in ids + [first]
    held[0].release()
    again = domains.reserve_domain()
    assert again.domain_id not in ids[1:] + [first]


def test_only_zero_length_port_files_old_enough_to_have_no_creator_are_stale(tmp_path):
    import time

    from fmfc_ros.runtime import shm_ports
    now = time.time()

    def make(name: str, size: int, age_s: float) -> None:
        (tmp_path / name).write_bytes(b'\0' * size)
        os.utime(tmp_path / name, (now - age_s, now - age_s))
    make('fastrtps_port7003', 0, 60.0)          # a killed creator's: stale
    make('fastrtps_port41411', 0, 5.0)          # exactly the age limit: stale
    make('fastrtps_port7004', 0, 1.0)           # may be being sized right now
    make('fastrtps_port7005', 52400, 600.0)     # a sized port (its owner may be gone:
    make('fastrtps_port7003_el', 0, 60.0)       # Fast DDS handles those itself)
    make('sem.fastrtps_port7003_mutex', 0, 60.0)
    make('fastrtps_0123456789abcdef', 0, 60.0)  # a participant's segment, not a port
    assert shm_ports.stale_port_files(tmp_path, now_s=now) == [
        tmp_path / 'fastrtps_port41411', tmp_path / 'fastrtps_port7003']
    assert shm_ports.remove_stale_port_files(tmp_path) == [
        tmp_path / 'fastrtps_port41411', tmp_path / 'fastrtps_port7003']
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        'fastrtps_0123456789abcdef', 'fastrtps_port7003_el', 'fastrtps_port7004',
        'fastrtps_port7005', 'sem.fastrtps_port7003_mutex']
    assert shm_ports.stale_port_files(tmp_path / 'missing') == []


@pytest.mark.dds
def test_a_node_starts_beside_a_port_left_zero_length_by_a_killed_process(ros_domain):
    """The CI-run hang, reproduced on this test's own domain: a zero-length shared-memory
    port file where the domain's first participant puts its user-data port (7400 + 250 *
    domain + 11, RTPS's port formula) makes rclpy.create_node of a participant that
    listens on shared memory (one without the package's profile, here the watcher) wait for
    ever; a node of the package removes it (an old, empty port file has no creator left),
    comes up, and the watcher after it."""
    import time

    from fmfc_ros.runtime.shm_ports import SHM_DIR
    port_file = SHM_DIR / f'fastrtps_port{7400 + 250 * ros_domain + 11}'
    # The domain is this test's alone (reserved), so a port file already there is a
    # sized one left by a killed participant of an earlier test on this domain (Fast DDS
    # reuses those); it is replaced by the trap.
    port_file.unlink(missing_ok=True)
    port_file.write_bytes(b'')
    old = time.time() - 60.0
    os.utime(port_file, (old, old))
    node = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run', 'attitude_controller'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The node removes the file before it creates its participant (which listens over
        # UDP only, config/fastdds.xml); only then may the watcher create its own (a peer
        # of the user's, without that profile, which would hang on the empty file).
        def empty() -> bool:
            try:
                return port_file.stat().st_size == 0 and port_file.stat().st_mtime <= old + 1.0
            except FileNotFoundError:
                return False
        deadline = time.monotonic() + 60.0
        while empty() and time.monotonic() < deadline and node.poll() is None:
            time.sleep(0.05)
        assert not empty(), 'the node left the zero-length port file in place'
        # Up means its participant exists: a watcher on the domain discovers the node.
        heard = subprocess.run([sys.executable, '-c', NODE_WATCHER, 'attitude_controller', '60'],
                               capture_output=True, text=True, timeout=120)
    finally:
        node.terminate()
        out, err = node.communicate(timeout=60)
        port_file.unlink(missing_ok=True)   # never leave the trap behind, whatever happened
    assert heard.stdout.strip() == 'found', (heard.stdout, heard.stderr, err[-2000:])
    assert node.returncode == 0, err[-2000:]
    # Who removed the trap is not asserted here: a process of a test running beside this
    # one may heal the machine first (heal() is machine-wide). That the node heals before
    # it creates its participant is checked in process below, where nothing interferes.


def test_a_node_heals_stale_ports_before_it_creates_its_participant(monkeypatch):
    """run_node calls shm_ports.heal (with the node's name) before rclpy.init."""
    import rclpy

    from fmfc_ros.runtime import process, shm_ports, stop
    calls = []

    class Stop(Exception):
        pass

    def init(*args, **kwargs):
        calls.append('rclpy.init')
        raise Stop
    monkeypatch.setattr(shm_ports, 'heal', lambda who: calls.append(f'heal {who}'))
    monkeypatch.setattr(rclpy, 'init', init)
    monkeypatch.setattr(stop, 'install', lambda: None)   # the test process keeps its own
    factory = lambda: None        # noqa: E731 - never reached
    factory.executable = 'some_node'
    with pytest.raises(Stop):
        process.run_node(factory, args=[])
    assert calls == ['heal some_node', 'rclpy.init']


NODE_WATCHER = textwrap.dedent('''
    import sys, time
    import rclpy
    rclpy.init()
    node = rclpy.create_node('watcher')
    deadline = time.monotonic() + float(sys.argv[2])
    found = False
    while time.monotonic() < deadline and not found:
        rclpy.spin_once(node, timeout_sec=0.1)
        found = sys.argv[1] in node.get_node_names()
    print('found' if found else 'not found')
''')


def test_a_young_empty_port_file_is_waited_for_then_removed_if_still_empty(tmp_path, capsys):
    from fmfc_ros.runtime import shm_ports
    young = tmp_path / 'fastrtps_port7003'
    young.write_bytes(b'')
    # Too young to judge when heal() starts: removed only because heal() waited for it.
    assert shm_ports.heal('test', tmp_path, min_age_s=0.5) == [young]
    assert not young.exists()
    assert f'[test] removed {young}' in capsys.readouterr().err
    sized = tmp_path / 'fastrtps_port7004'
    sized.write_bytes(b'\0' * 16)
    assert shm_ports.heal('test', tmp_path, min_age_s=0.5) == [] and sized.exists()
