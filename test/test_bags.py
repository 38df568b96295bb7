"""Bags: written by the recorder over DDS, read by an independent reader, analysed,
replayed, recovered after crashes, and refused clearly when bad."""
import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.bag.writer import BagError, BagWriter, TopicInfo
from fmfc_ros.messages.types import decoded
from graph_helpers import Probe, launch_command

REPO = Path(__file__).resolve().parent.parent

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def fmfc(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', *args], capture_output=True,
                          text=True, timeout=timeout)


def independent_counts(bag: Path) -> dict[str, int]:
    """Per-topic counts of messages the rosbags library reads and deserialises."""
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    """One 20 s lockstep square (FiPD, wind) with its bag, shared by the tests below."""
    from conftest import next_domain_id
    import os
    out = tmp_path_factory.mktemp('bagrun') / 'run'
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    proc = subprocess.run(launch_command(out, '--scenario', 'wind', '--duration', '20'),
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.dds
def test_bag_is_read_by_an_independent_reader_and_counts_match_the_summary(recorded_run):
    out, report = recorded_run
    bag = out / 'bag'
    summary = json.loads((out / 'summary.json').read_text())
    counts = independent_counts(bag)
    recorded = {t: v['recorded'] for t, v in summary['topics'].items() if v['recorded']}
    assert counts == recorded
    assert all(v['received'] == v['recorded'] for t, v in summary['topics'].items()
               if t in counts)
    for topic in ('/clock', '/hummingbird/odometry_sensor1/odometry',
                  '/hummingbird/ground_truth/odometry', '/hummingbird/wind_speed',
                  '/hummingbird/command/motor_speed', '/hummingbird/command/attitude_thrust',
                  '/hummingbird/position_controller/state', '/hummingbird/metrics',
                  '/hummingbird/command/trajectory'):
        assert counts.get(topic, 0) > 0, topic
    assert counts['/hummingbird/ground_truth/odometry'] == 2000
    meta = (bag / 'metadata.yaml').read_text()
    assert 'storage_identifier: mcap' in meta and 'serialization_format: cdr' in meta


@pytest.mark.dds
def test_bag_schemas_and_channels_follow_the_ros2_profile(recorded_run):
    out, _ = recorded_run
    from mcap.reader import make_reader
    with (out / 'bag' / 'bag_0.mcap').open('rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == 'cdr' and schema.encoding == 'ros2msg'
        assert 'offered_qos_profiles' in channel.metadata
    odometry = next(s for s in summary.schemas.values() if s.name == 'nav_msgs/msg/Odometry')
    text = odometry.data.decode()
    assert '=' * 80 + '\nMSG: geometry_msgs/msg/PoseWithCovariance' in text
    assert 'MSG: builtin_interfaces/msg/Time' in text


@pytest.mark.dds
def test_bag_records_the_runs_configuration(recorded_run):
    out, _ = recorded_run
    with BagReader(out / 'bag') as reader:
        config = reader.run_configuration()
    run = config['run']
    assert (run['controller'], run['scenario'], run['trajectory']) == ('fipd', 'wind', 'square')
    assert run['package_version'] and 'unknown' not in run['package_version']
    # The commit of this checkout (CI runs a fresh clone), '-dirty' when it has changes.
    head = subprocess.run(['git', '-C', str(REPO), 'rev-parse', 'HEAD'], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert run['git_commit'] in (head, f'{head}-dirty')
    position = config['parameters/hummingbird/position_controller']
    assert position['controller_type'] == 'fipd' and position['ipd.kp'] == [0.65, 0.65, 8.3]
    assert config['parameters/hummingbird/sim_node']['scenario'] == 'wind'


@pytest.mark.dds
def test_offline_metrics_equal_the_online_ones(recorded_run):
    out, report = recorded_run
    result = fmfc('bag', 'metrics', str(out / 'bag'), '--json')
    assert result.returncode == 0, result.stderr
    offline = json.loads(result.stdout)
    for key in ('ise', 'isci', 'rms_error_m', 'max_abs_error_m', 'samples'):
        assert offline[key] == report[key], key


@pytest.mark.dds
def test_plot_and_compare_read_the_bag(recorded_run, tmp_path):
    out, report = recorded_run
    result = fmfc('bag', 'plot', str(out / 'bag'), str(out / 'bag'), '--out', str(tmp_path))
    assert result.returncode == 0, result.stderr
    files = sorted(p.name for p in tmp_path.glob('*.png'))
    assert files == ['comparison_gains.png', 'comparison_paths.png', 'comparison_tracking.png']
    compare = fmfc('bag', 'compare', str(out / 'bag'), '--json')
    assert json.loads(compare.stdout)[0]['ise'] == report['ise']


@pytest.mark.dds
def test_plot_labels_two_runs_of_the_same_controller_and_scenario_by_their_directories(
        recorded_run, tmp_path):
    from fmfc_ros.cli.bag import run_labels
    out, _ = recorded_run
    bags = []
    for name in ('A', 'B'):
        shutil.copytree(out / 'bag', tmp_path / name / 'bag')
        bags.append(str(tmp_path / name / 'bag'))
    configs = []
    for bag in bags:
        with BagReader(bag) as reader:
            configs.append((bag, reader.run_configuration()))
    assert run_labels(configs[:1]) == ['fipd wind']
    assert run_labels(configs) == ['A', 'B']
    result = fmfc('bag', 'plot', *bags, '--out', str(tmp_path / 'figures'))
    assert result.returncode == 0, result.stderr


@pytest.mark.dds
def test_replaying_a_bag_into_a_fresh_recorder_gives_the_same_messages(recorded_run, ros_domain,
                                                                       tmp_path):
    out, report = recorded_run
    new_bag, new_summary = tmp_path / 'replayed', tmp_path / 'summary.json'
    recorder = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run', 'metrics_recorder',
                                 '--ros-args', '-r', '__ns:=/hummingbird',
                                 '-p', f'bag_path:={new_bag}', '-p', f'summary_path:={new_summary}',
                                 '-p', 'use_sim_time:=true'],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The player starts once the recorder reads every played topic (it subscribes to
        # each as its publisher appears), not after a guessed delay.
        play = fmfc('bag', 'play', str(out / 'bag'), '--rate', '4', '--wait-for-subscribers', '30',
                    '--wait-for', '/hummingbird/metrics_recorder',
                    '--exclude', '/hummingbird/metrics', '.*/lockstep/ready', timeout=300)
        assert play.returncode == 0, play.stderr
        assert 'acknowledged' not in play.stderr, play.stderr
        # Stop the recorder once it has taken the run's last metrics instant (not after a
        # fixed time: on a loaded machine it lags the player).
        with BagReader(out / 'bag') as reader:
            last_metrics_s = max(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 for _, _, msg
                                 in decoded(reader, {'/hummingbird/metrics'}))
        _wait_for_metrics(last_metrics_s)
        recorder.send_signal(signal.SIGINT)
        recorder.communicate(timeout=60)
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0

    def messages(bag):
        with BagReader(bag) as reader:
            per_topic: dict[str, list[bytes]] = {}
            for topic, _, data in reader.messages():
                per_topic.setdefault(topic, []).append(data)
        return per_topic
    original, replayed = messages(out / 'bag'), messages(new_bag)
    skipped = {'/hummingbird/metrics', '/hummingbird/lockstep/ready'}
    for topic, data in original.items():
        if topic not in skipped:
            assert replayed.get(topic) == data, topic
    # The fresh recorder, fed the replay, computes the same metrics.
    summary = json.loads(new_summary.read_text())
    assert (summary['ise'], summary['isci'], summary['samples']) == \
        (report['ise'], report['isci'], report['samples'])


@pytest.mark.dds
def test_sigterm_to_the_recorder_mid_run_leaves_a_complete_bag(ros_domain, tmp_path):
    out = tmp_path / 'run'
    launch = subprocess.Popen(launch_command(out, '--duration', '60', '--set',
                                             'sim_node.lockstep.command_timeout_s=3'),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_metrics(seconds=5.0)
        _signal_recorder(out, 'TERM')
        launch.communicate(timeout=120)
    finally:
        if launch.poll() is None:
            launch.kill()
    summary = json.loads((out / 'summary.json').read_text())
    counts = independent_counts(out / 'bag')
    assert counts == {t: v['recorded'] for t, v in summary['topics'].items() if v['recorded']}
    assert 0 < counts['/hummingbird/ground_truth/odometry'] < 6000


def _signal_recorder(out: Path, signal_name: str) -> None:
    """Signal the recorder of the run whose outputs go to ``out`` (its params file is
    under ``out``, so only that run's recorder matches); reads /proc, needs no pkill."""
    wanted = f'{out}/params'
    matched = []
    for cmdline in Path('/proc').glob('[0-9]*/cmdline'):
        try:
            args = cmdline.read_bytes().decode(errors='replace').split('\0')
        except OSError:
            continue                    # gone meanwhile
        if any('metrics_recorder' in a for a in args) and any(wanted in a for a in args):
            matched.append(int(cmdline.parent.name))
    assert matched, f'no recorder process of {out} found'
    for pid in matched:
        os.kill(pid, getattr(signal, f'SIG{signal_name}'))


def _wait_for_metrics(seconds: float, timeout: float = 120.0) -> float:
    """Wait until the recorder's metrics report ``seconds`` of sim time; returns the last
    stamp seen (s)."""
    probe = Probe('metrics_probe')
    try:
        metrics = probe.subscribe(DiagnosticArray, '/hummingbird/metrics', latched=True)

        def stamp_s(msg) -> float:
            return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        assert probe.spin_until(lambda: metrics and stamp_s(metrics[-1]) >= seconds, timeout)
        last = metrics[-1].header.stamp
        return last.sec + last.nanosec * 1e-9
    finally:
        probe.close()


def _ground_truth_stamps(bag: Path) -> list[float]:
    with BagReader(bag) as reader:
        return sorted(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                      for _, _, msg in decoded(reader, {'/hummingbird/ground_truth/odometry'}))


def _flushed_ground_truth_stamps(bag: Path, copy: Path, until_s: float) -> list[float]:
    """Copy the bag being written and recover the copy until it holds ground truth up to
    ``until_s`` of sim time; the stamps of that copy (what was on disk). A recorder that
    never flushes ends at the test's time limit (pytest.ini)."""
    while True:
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(bag, copy)
        if fmfc('bag', 'recover', str(copy)).returncode == 0:
            stamps = _ground_truth_stamps(copy)
            if stamps and stamps[-1] >= until_s:
                return stamps
        time.sleep(0.2)


@pytest.mark.dds
def test_sigkill_leaves_a_file_that_recover_restores_losing_only_the_last_flush(ros_domain,
                                                                                tmp_path):
    out = tmp_path / 'run'
    launch = subprocess.Popen(launch_command(out, '--duration', '60', '--set',
                                             'metrics_recorder.bag_flush_interval_s=0.2',
                                             '--set', 'sim_node.lockstep.command_timeout_s=3'),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_metrics(seconds=8.0)
        # What the recorder has flushed by now, read from a copy of its open bag (the
        # recorder keeps writing): the kill must not lose any of it.
        flushed = _flushed_ground_truth_stamps(out / 'bag', tmp_path / 'copy', until_s=5.0)
        _signal_recorder(out, 'KILL')
        launch.communicate(timeout=120)
    finally:
        if launch.poll() is None:
            launch.kill()
    bag = out / 'bag'
    assert not (bag / 'metadata.yaml').exists()
    info = fmfc('bag', 'info', str(bag))
    assert info.returncode == 2 and 'fmfc bag recover' in info.stderr
    recovered = fmfc('bag', 'recover', str(bag))
    assert recovered.returncode == 0, recovered.stderr
    counts = independent_counts(bag)
    stamps = _ground_truth_stamps(bag)
    # Contiguous from t = 0 and holding everything that had been flushed before the kill.
    assert stamps[0] == 0.0 and len(stamps) == round(stamps[-1] * 100) + 1
    assert stamps[:len(flushed)] == flushed
    assert counts['/hummingbird/ground_truth/odometry'] == len(stamps)


def test_bad_bags_give_one_clear_line_and_no_traceback(tmp_path, recorded_run):
    out, _ = recorded_run
    good = out / 'bag' / 'bag_0.mcap'
    truncated = tmp_path / 'truncated'
    truncated.mkdir()
    data = good.read_bytes()
    (truncated / 'truncated_0.mcap').write_bytes(data[:len(data) // 2])
    not_mcap = tmp_path / 'notes.mcap'
    not_mcap.write_text('hello')
    only_clock = tmp_path / 'only_clock'
    writer = BagWriter(only_clock)
    channel = writer.add_topic(TopicInfo('/clock', 'rosgraph_msgs/msg/Clock'))
    writer.write(channel, 0, b'\x00\x01\x00\x00' + bytes(8))
    writer.close()
    cases = [
        (tmp_path / 'missing', 'no bag at'),
        (truncated, 'is incomplete or damaged'),
        (not_mcap, 'is not an MCAP file'),
        (only_clock, 'lacks the topics the metrics need'),
    ]
    for path, message in cases:
        result = fmfc('bag', 'metrics', str(path))
        assert result.returncode == 2, (path, result.stderr)
        assert message in result.stderr and 'Traceback' not in result.stderr


def test_an_existing_bag_is_never_overwritten_unless_asked(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.close()
    with pytest.raises(BagError, match='exists; it is never overwritten unless asked'):
        BagWriter(tmp_path / 'bag')
    BagWriter(tmp_path / 'bag', overwrite=True).close()
    (tmp_path / 'other').mkdir()
    (tmp_path / 'other' / 'keep.txt').write_text('mine')
    with pytest.raises(BagError, match='is not a bag directory; not overwriting it'):
        BagWriter(tmp_path / 'other', overwrite=True)
    with pytest.raises(BagError, match='cannot create bag'):
        BagWriter(tmp_path / 'other' / 'keep.txt' / 'bag')


def test_a_failing_write_says_so_and_keeps_what_was_flushed(tmp_path, monkeypatch):
    import builtins
    import fmfc_ros.bag.writer as writer_module

    class FillsUp:
        """A file that runs out of space after ``limit`` bytes."""

        def __init__(self, path, limit):
            self._f = builtins.open(path, 'wb')
            self.limit = limit

        def write(self, data):
            if self._f.tell() + len(data) > self.limit:
                raise OSError(errno.ENOSPC, 'No space left on device')
            return self._f.write(data)

        def __getattr__(self, name):
            return getattr(self._f, name)

    monkeypatch.setattr(writer_module, 'open', lambda path, mode: FillsUp(path, 60_000),
                        raising=False)
    writer = BagWriter(tmp_path / 'bag', chunk_size_bytes=2000, compression='none')
    channel = writer.add_topic(TopicInfo('/clock', 'rosgraph_msgs/msg/Clock'))
    payload = b'\x00\x01\x00\x00' + bytes(8)
    written = 0
    with pytest.raises(BagError, match='No space left on device'):
        for i in range(100_000):
            writer.write(channel, i, payload)
            written += 1
            if i % 100 == 99:
                writer.flush()
    with pytest.raises(BagError):
        writer.close()
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    monkeypatch.undo()
    shutil.copytree(tmp_path / 'bag', tmp_path / 'copy')
    result = fmfc('bag', 'recover', str(tmp_path / 'copy'))
    assert result.returncode == 0, result.stderr
    with BagReader(tmp_path / 'copy') as reader:
        assert 0 < reader.message_count <= written


def test_the_recorder_drains_what_is_queued_even_when_descheduled_longer_than_its_quiet_time(
        monkeypatch):
    """At a stop the recorder spins until its executor has found nothing for quiet_s. Here
    a timer runs first and the process is descheduled 0.4 s during it (a loaded machine),
    with messages still queued behind: a rule on the wall time since the last message
    would stop there and lose them; the recorder takes every one."""
    from fmfc_ros.nodes import metrics_recorder

    class Node:
        received = 0

        def activity(self):
            return self.received

    node = Node()

    class Executor:
        queue = ['timer'] + ['message'] * 20

        def add_node(self, _):
            pass

        def remove_node(self, _):
            pass

        def spin_once(self, timeout_sec):
            if not self.queue:
                time.sleep(timeout_sec)
                return
            event = self.queue.pop(0)
            if event == 'timer':
                time.sleep(0.4)
            else:
                node.received += 1

    monkeypatch.setattr(metrics_recorder, 'make_executor', Executor)
    monkeypatch.setattr(metrics_recorder.stop, 'requested', lambda: True)
    metrics_recorder.spin_and_drain(node, quiet_s=0.3)
    assert node.received == 20


def test_a_timer_that_cuts_every_wait_short_does_not_keep_the_recorder_draining(monkeypatch):
    """A node that never met its peers keeps its start handshake's timer (every 0.02 s):
    each wait of the drain then ends early. With nothing else arriving, the drain ends
    once it has seen quiet_s of such waits (the old rule counted none of them and drained
    until limit_s: 10.4 s from SIGINT to exit, a recorder run on its own)."""
    from fmfc_ros.nodes import metrics_recorder

    class Node:
        def activity(self):
            return 0

    spins = []

    class Executor:
        def add_node(self, _):
            pass

        def remove_node(self, _):
            pass

        def spin_once(self, timeout_sec):
            spins.append(timeout_sec)
            time.sleep(0.02)            # the handshake timer's callback

    monkeypatch.setattr(metrics_recorder, 'make_executor', Executor)
    monkeypatch.setattr(metrics_recorder.stop, 'requested', lambda: True)
    metrics_recorder.spin_and_drain(Node(), quiet_s=0.3, limit_s=10.0)
    # Each return took at least 0.02 s, so 0.3 s of them is at most 15 (+1 for rounding);
    # draining to limit_s would have taken about 500.
    assert 6 <= len(spins) <= 16, len(spins)
