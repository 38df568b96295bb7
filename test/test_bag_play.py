"""`fmfc bag play`: which topics its patterns select, what it publishes and in which order
(bag time, /clock), every pair of its options' values, and clean stops at any moment.

The DDS tests play a small bag made here, shaped like a recorded run's (namespace
hummingbird, the lockstep handshake's messages first, transient-local publishers), to a
probe in the test process that subscribes to every topic with default QoS (reliable,
volatile; a deep history so that a slow probe loses nothing) and takes the raw bytes with
each message's source timestamp: sorted by it, the messages are in the order the player
published them, whatever order the probe's executor took them in.
"""
import itertools
import signal
import subprocess
import sys
import time

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from fmfc_ros.messages import cdr

from fmfc_ros.runtime import stop
from fmfc_ros.bag.selection import (Due, TopicPattern, check_rate, name_forms, schedule,
                               select_topics, wall_offset_s)
from fmfc_ros.bag.reader import BagReader
from fmfc_ros.messages.types import message_class
from fmfc_ros.bag.writer import BagError, BagWriter, TopicInfo, qos_dict
from fmfc_ros.model.samples import OdometrySample, ReferenceSample
from graph_helpers import Probe

PERIOD_NS = 10_000_000
STEPS = 41                      # 0 .. 0.4 s
NS = '/hummingbird'
ODOMETRY = f'{NS}/odometry_sensor1/odometry'
TRUTH = f'{NS}/ground_truth/odometry'
TRAJECTORY = f'{NS}/command/trajectory'
READY = f'{NS}/lockstep/ready'
CLOCK = '/clock'
ALL = (CLOCK, READY, ODOMETRY, TRUTH, TRAJECTORY)
TYPES = {CLOCK: 'rosgraph_msgs/msg/Clock', READY: 'std_msgs/msg/String',
         ODOMETRY: 'nav_msgs/msg/Odometry', TRUTH: 'nav_msgs/msg/Odometry',
         TRAJECTORY: 'trajectory_msgs/msg/MultiDOFJointTrajectory'}
OFFERED = [qos_dict('keep_last', 100, 'reliable', 'transient_local', 0, 0, 'automatic', 0,
                    False)]


def make_bag(path):
    """The small bag: two handshake messages, then per 10 ms /clock, the odometries and
    the reference, logged at their stamps."""
    writer = BagWriter(path)
    channels = {t: writer.add_topic(TopicInfo(t, TYPES[t], OFFERED)) for t in ALL}
    for i in range(2):
        writer.write(channels[READY], 0, serialize_message(String(data=f'node {i} ready')))
    for k in range(STEPS):
        t = k * PERIOD_NS
        odom = OdometrySample(t, (0.01 * k, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), (0.1, 0, 0), (0, 0, 0))
        ref = ReferenceSample(t + 5 * PERIOD_NS, (0.0, 0.0, 1.0), (1.0, 0, 0, 0), (0, 0, 0),
                              (0, 0, 0), (0, 0, 0), (0, 0, 0))
        writer.write(channels[CLOCK], t, cdr.encode_clock(t))
        writer.write(channels[ODOMETRY], t,
                     cdr.encode_odometry(odom, 'hummingbird/odometry_sensor1'))
        writer.write(channels[TRAJECTORY], t, cdr.encode_trajectory([ref]))
        writer.write(channels[TRUTH], t, cdr.encode_odometry(odom, 'hummingbird/base_link'))
    writer.close()
    return path


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    return make_bag(tmp_path_factory.mktemp('play') / 'bag')


def recorded(bag):
    """(topic, log time, bytes) in file order."""
    with BagReader(bag) as reader:
        return list(reader.messages())


# -- what the patterns select (no DDS) -------------------------------------------------------
@pytest.mark.parametrize('pattern, selected', [
    ('odometry_sensor1', {ODOMETRY}),                       # a namespace, relative
    ('odometry_sensor1/odometry', {ODOMETRY}),              # a relative name
    ('command/trajectory', {TRAJECTORY}),
    ('trajectory', {TRAJECTORY}),
    ('odometry', {ODOMETRY, TRUTH}),                        # the last component of both
    ('odom.*', {ODOMETRY, TRUTH}),
    ('odom', set()),                                        # never part of a component
    ('sensor1/odometry', set()),
    (ODOMETRY, {ODOMETRY}),                                 # the full name
    ('/hummingbird', {READY, ODOMETRY, TRUTH, TRAJECTORY}), # an absolute namespace
    ('hummingbird', {READY, ODOMETRY, TRUTH, TRAJECTORY}),
    ('/odometry_sensor1', set()),                           # absolute: from the root only
    ('clock', {CLOCK}),
    ('.*/lockstep/ready', {READY}),
    ('.*', set(ALL)),
])
def test_a_pattern_selects_the_topics_it_matches_in_whole_name_components(pattern, selected):
    p = TopicPattern.parse('--topics', pattern)
    assert {t for t in ALL if p.matches(t)} == selected


def test_name_forms_are_the_full_name_and_every_run_of_whole_components():
    assert set(name_forms('/a/b/c')) == {'/a/b/c', 'a/b/c', 'a/b', '/a/b', 'b/c', 'a', '/a',
                                         'b', 'c'}


def test_the_reported_bug_command_selects_the_odometry_and_the_reference():
    include = [TopicPattern.parse('--topics', p)
               for p in ('odometry_sensor1', 'command/trajectory')]
    selection = select_topics(ALL, include, [], clock=True)
    assert selection.topics == (TRAJECTORY, ODOMETRY)


def test_with_clock_the_recorded_clock_is_never_selected_and_may_leave_only_the_players():
    include = [TopicPattern.parse('--topics', 'clock')]
    assert select_topics(ALL, include, [], clock=True).topics == ()
    assert select_topics(ALL, include, [], clock=False).topics == (CLOCK,)
    assert CLOCK not in select_topics(ALL, [], [], clock=True).topics


@pytest.mark.parametrize('include, exclude, message', [
    (['odom'], [], "--topics odom: no topic of the bag matches"),
    (['clock', 'nothing', 'odom'], [], '--topics nothing odom: no topic of the bag matches'),
    ([], ['.*'], 'nothing to play'),
    (['odometry'], ['hummingbird'], 'nothing to play'),
])
def test_a_selection_that_plays_nothing_or_a_pattern_that_matches_nothing_is_refused(
        include, exclude, message):
    with pytest.raises(BagError, match=message):
        select_topics(ALL, [TopicPattern.parse('--topics', p) for p in include],
                      [TopicPattern.parse('--exclude', p) for p in exclude], clock=False)


def test_an_exclude_that_matches_nothing_is_reported_not_refused():
    exclude = [TopicPattern.parse('--exclude', p) for p in ('wind_speed', 'clock')]
    selection = select_topics(ALL, [], exclude, clock=False)
    assert selection.unused_excludes == ('wind_speed',) and CLOCK not in selection.topics


def test_bad_patterns_and_rates_are_refused_naming_them():
    with pytest.raises(BagError, match=r"--exclude '\(' is not a regular expression"):
        TopicPattern.parse('--exclude', '(')
    for rate in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(BagError, match='must be a positive finite number'):
            check_rate(rate)


def test_an_empty_topic_set_reads_no_message_and_none_reads_all(small_bag):
    with BagReader(small_bag) as reader:
        assert list(reader.messages(set())) == []
        assert len(list(reader.messages(None))) == 2 + 4 * STEPS


# -- the schedule (no DDS) -------------------------------------------------------------------
def test_clock_ticks_come_before_the_messages_logged_at_or_after_them_up_to_the_end():
    messages = [('/a', 0, b'0'), ('/a', 15, b'1'), ('/b', 15, b'2'), ('/a', 20, b'3')]
    out = list(schedule(messages, 0, 35, clock_period_ns=10))
    assert out == [Due(0), Due(0, '/a', b'0'), Due(10), Due(15, '/a', b'1'), Due(15, '/b', b'2'),
                   Due(20), Due(20, '/a', b'3'), Due(30)]
    assert list(schedule(messages, 0, 35)) == [Due(t, topic, d) for topic, t, d in messages]


def test_the_rate_divides_the_wall_time_of_every_bag_instant():
    for rate in (0.5, 1.0, 4.0):
        assert [wall_offset_s(t, 1_000_000_000, rate) for t in (1_000_000_000, 3_000_000_000)] \
            == [0.0, 2.0 / rate]


# -- over DDS --------------------------------------------------------------------------------
def fmfc_play(bag, *args):
    return [sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'play', str(bag), *args]


class Listener:
    """The probe's subscriptions to every topic of the bag: raw bytes with their source
    timestamps, default QoS."""

    def __init__(self, name='play_probe', topics=ALL):
        self.probe = Probe(name)
        self.received = []          # (source timestamp, topic, bytes)
        qos = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        for topic in topics:
            self.probe.node.create_subscription(
                message_class(TYPES[topic]), topic,
                lambda data, info, t=topic: self.received.append(
                    (info['source_timestamp'], t, bytes(data))), qos, raw=True)

    def ordered(self):
        return [(t, d) for _, t, d in sorted(self.received, key=lambda r: r[0])]

    def of(self, topic):
        return [d for t, d in self.ordered() if t == topic]

    def close(self):
        self.probe.close()


def _play_and_listen(bag, args, timeout=120):
    listener = Listener()
    try:
        proc = subprocess.Popen(fmfc_play(bag, '--wait-for-subscribers', '30', *args),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < deadline:
            listener.probe.executor.spin_once(timeout_sec=0.05)
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate()
        listener.probe.drain([listener.received], quiet_s=0.5)
        return proc.returncode, out, err, listener.ordered()
    finally:
        listener.close()


TOPIC_CHOICES = {
    'all': ((), set(ALL)),
    'relative': (('--topics', 'odometry_sensor1', 'command/trajectory', 'clock'),
                 {ODOMETRY, TRAJECTORY, CLOCK}),
    'full': (('--topics', '/hummingbird/.*'), {READY, ODOMETRY, TRUTH, TRAJECTORY}),
}
EXCLUDE_CHOICES = {'none': ((), set()), 'odometry': (('--exclude', 'odometry'), {ODOMETRY, TRUTH})}


def same_messages(received, expected) -> bool:
    """The same topics and bytes in the same order; the DDS layer may pad a raw message
    to a multiple of 4 bytes with zeros (seen on std_msgs/String), which is not a change."""
    def padded_equal(got, want):
        tail = got[len(want):]
        return got[:len(want)] == want and len(tail) == (-len(want)) % 4 and not any(tail)
    for i, ((t, d), (u, e)) in enumerate(zip(received, expected)):
        assert t == u and padded_equal(d, e), (
            f'message {i} of {len(expected)}: got {t} {d[:16].hex()}..., expected {u} '
            f'{e[:16].hex()}...; received topics {[t for t, _ in received[:i + 3]][-6:]}')
    assert len(received) == len(expected), f'{len(received)} received, {len(expected)} expected'
    return True


def expected_order(bag, topics, clock):
    """What the player must publish, in order: the selected messages in file order, and
    with --clock a tick every 10 ms of bag time before the messages logged at or after it
    (computed here from the bag, not with the player's code)."""
    out, tick = [], 0
    for topic, log_ns, data in recorded(bag):
        if topic not in topics:
            continue
        while clock and tick <= log_ns:
            out.append((CLOCK, cdr.encode_clock(tick)))
            tick += PERIOD_NS
        out.append((topic, data))
    while clock and tick <= (STEPS - 1) * PERIOD_NS:
        out.append((CLOCK, cdr.encode_clock(tick)))
        tick += PERIOD_NS
    return out


def expected_topics(topics, exclude, clock) -> set[str]:
    return TOPIC_CHOICES[topics][1] - EXCLUDE_CHOICES[exclude][1] - ({CLOCK} if clock else set())


@pytest.mark.parametrize('topics, exclude, clock', list(itertools.product(
    TOPIC_CHOICES, EXCLUDE_CHOICES, (False, True))))
def test_every_combination_of_topics_exclude_and_clock_selects_the_expected_topics(
        topics, exclude, clock):
    include = [TopicPattern.parse('--topics', p) for p in TOPIC_CHOICES[topics][0][1:]]
    excluded = [TopicPattern.parse('--exclude', p) for p in EXCLUDE_CHOICES[exclude][0][1:]]
    assert set(select_topics(ALL, include, excluded, clock=clock).topics) == \
        expected_topics(topics, exclude, clock)


#: Every pair of option values (topics x exclude x clock x rate) in at least one run: a
#: pairwise covering array, 6 runs instead of the product's 24 (each starts a player and
#: waits for DDS discovery). The selection alone is checked on the whole product above.
PAIRWISE_RUNS = [('all', 'none', False, '1'), ('all', 'odometry', True, '8'),
                 ('relative', 'none', True, '8'), ('relative', 'odometry', False, '1'),
                 ('full', 'none', False, '8'), ('full', 'odometry', True, '1')]


def test_the_runs_cover_every_pair_of_option_values():
    choices = (TOPIC_CHOICES, EXCLUDE_CHOICES, (False, True), ('1', '8'))
    for a, b in itertools.combinations(range(4), 2):
        wanted = set(itertools.product(choices[a], choices[b]))
        assert {(run[a], run[b]) for run in PAIRWISE_RUNS} == wanted, (a, b)


@pytest.mark.dds
@pytest.mark.parametrize('topics, exclude, clock, rate', PAIRWISE_RUNS)
def test_play_publishes_the_selected_messages_and_clock_in_bag_order_for_every_pair_of_options(
        small_bag, ros_domain, topics, exclude, clock, rate):
    topic_args, exclude_args = TOPIC_CHOICES[topics][0], EXCLUDE_CHOICES[exclude][0]
    expected = expected_topics(topics, exclude, clock)
    args = [*topic_args, *exclude_args, '--rate', rate] + (['--clock'] if clock else [])
    code, out, err, received = _play_and_listen(small_bag, args)
    assert code == 0 and 'Traceback' not in err and 'acknowledged' not in err, err
    # Exactly the selected topics' recorded bytes (so their counts and stamps) and, with
    # --clock, the player's own ticks from the bag's time, in the order the bag says.
    assert same_messages(received, expected_order(small_bag, expected, clock))
    assert out.startswith(f'played {len(received) - (STEPS if clock else 0)} messages on '
                          f'{len(expected)} topics')


#: A reader in a process of its own, default QoS: it says when its first message came.
FROZEN_READER = f"""
import rclpy
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node('frozen_reader')
def first(msg):
    print('got', flush=True)
node.create_subscription(Odometry, '{ODOMETRY}', first, 10)
rclpy.spin(node)
"""


@pytest.mark.dds
def test_a_reader_that_never_acknowledges_is_named_when_the_player_gives_up_on_it(
        small_bag, ros_domain):
    """The player waits (ACK_TIMEOUT_S) for its readers to acknowledge what it sent, and if
    one never does (here: a reader process frozen mid-play) it says so, naming the topic,
    instead of exiting as if all had been delivered."""
    reader = subprocess.Popen([sys.executable, '-c', FROZEN_READER], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    player = None
    try:
        player = subprocess.Popen(fmfc_play(small_bag, '--topics', 'odometry_sensor1',
                                            '--rate', '0.1', '--wait-for-subscribers', '30'),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert reader.stdout.readline().strip() == 'got'
        reader.send_signal(signal.SIGSTOP)       # from here it acknowledges nothing
        out, err = player.communicate(timeout=120)
    finally:
        reader.send_signal(signal.SIGCONT)
        reader.kill()
        reader.communicate()
        if player is not None and player.poll() is None:
            player.kill()
    assert player.returncode == 0, err
    assert f'not every reader had acknowledged every message of {ODOMETRY}' in err, err


@pytest.mark.dds
def test_the_reported_bug_command_plays_the_odometry_and_reference_with_the_bags_clock(
        small_bag, ros_domain):
    code, out, err, received = _play_and_listen(
        small_bag, ['--clock', '--topics', 'odometry_sensor1', 'command/trajectory'])
    assert code == 0 and 'Traceback' not in err and 'KeyError' not in err, err
    assert same_messages(received, expected_order(small_bag, {ODOMETRY, TRAJECTORY}, clock=True))


@pytest.mark.dds
def test_loop_plays_the_bag_again_until_sigint_which_ends_it_with_exit_0(small_bag, ros_domain):
    listener = Listener('loop_probe')
    try:
        proc = subprocess.Popen(fmfc_play(small_bag, '--loop', '--clock', '--rate', '4',
                                          '--topics', 'odometry_sensor1',
                                          '--wait-for-subscribers', '30'),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Until the third pass has begun: two whole passes seen.
        assert listener.probe.spin_until(
            lambda: sum(t == ODOMETRY for _, t, _ in listener.received) > 2 * STEPS, 120)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
        listener.probe.drain([listener.received], quiet_s=0.5)
        received = listener.ordered()
    finally:
        if proc.poll() is None:
            proc.kill()
        listener.close()
    assert proc.returncode == 0 and 'Traceback' not in err, err
    assert out.startswith('stopped by SIGINT after') and '(' in out
    passes = int(out.rsplit('(', 1)[1].split()[0])
    one_pass = expected_order(small_bag, {ODOMETRY}, clock=True)
    assert passes >= 2 and received[:2 * len(one_pass)] == one_pass * 2
    # Every later pass starts again from the bag's beginning, clock included, until the
    # stop (how many passes begin before the SIGINT lands depends on the machine's load).
    repeated = one_pass * (len(received) // len(one_pass) + 1)
    assert received == repeated[:len(received)]


def test_a_node_to_wait_for_is_found_by_its_full_or_relative_name():
    from fmfc_ros.nodes.bag_player import missing_nodes
    readers = frozenset({'/hummingbird/position_controller', '/play_probe'})
    assert missing_nodes(('/hummingbird/position_controller', 'position_controller',
                          'hummingbird/position_controller', 'play_probe'), readers) == []
    assert missing_nodes(('controller', '/position_controller', 'attitude_controller'),
                         readers) == ['controller', '/position_controller', 'attitude_controller']


@pytest.mark.dds
def test_play_refuses_to_start_without_a_node_it_was_told_to_wait_for(small_bag, ros_domain):
    # 20 s: long enough that the player has surely discovered the test's own reader, which
    # the refusal names (within 3 s it once had not, on a loaded machine: "readers: none").
    code, out, err, received = _play_and_listen(
        small_bag, ['--wait-for', '/hummingbird/position_controller', '--wait-for-subscribers',
                    '20', '--topics', 'odometry_sensor1/odometry'])
    assert code == 2 and 'Traceback' not in err and received == []
    assert 'waited 20 s for /hummingbird/position_controller to read the played topics' in err
    assert '/play_probe' in err


def _signal_when(bag, sig, ready, args=(), listener=None):
    """Start a player (signals blocked until it has taken them over, so that one sent
    at once is delivered to it), wait until ``ready()``, signal it; (exit code, stdout,
    stderr)."""
    with stop.blocked_in_children():
        proc = subprocess.Popen(fmfc_play(bag, *args), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not ready(proc) and time.monotonic() < deadline:
            if listener is not None:
                listener.probe.executor.spin_once(timeout_sec=0.02)
            else:
                time.sleep(0.02)
        assert proc.poll() is None, 'the player ended before it was signalled'
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, out, err


@pytest.mark.dds
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('delay_s', [0.0, 0.3, 1.0])
def test_a_stop_signal_while_starting_ends_play_with_exit_0_and_no_traceback(
        small_bag, ros_domain, sig, delay_s):
    start = time.monotonic()
    code, out, err = _signal_when(small_bag, sig, lambda p: time.monotonic() - start >= delay_s,
                                  ('--wait-for-subscribers', '60'))
    assert code == 0 and 'Traceback' not in err, err


@pytest.mark.dds
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_while_waiting_for_subscribers_ends_play_with_exit_0(
        small_bag, ros_domain, sig):
    def waiting(proc):
        # Its publishers are visible before the player is built whole (a signal then is
        # one "before playing"): wait for the line that says it is waiting.
        line = proc.stderr.readline()
        return not line or 'waiting up to 60 s for readers' in line
    code, out, err = _signal_when(small_bag, sig, waiting,
                                  ('--topics', 'odometry', '--wait-for-subscribers', '60'))
    assert code == 0 and 'Traceback' not in err, err
    assert out.startswith(f'stopped by {sig.name} after 0 messages')


@pytest.mark.dds
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_while_playing_ends_play_with_exit_0(small_bag, ros_domain, sig):
    listener = Listener('playing_probe')
    try:
        code, out, err = _signal_when(
            small_bag, sig, lambda _: len(listener.received) > 10,
            ('--rate', '0.05', '--wait-for-subscribers', '30'), listener=listener)
    finally:
        listener.close()
    assert code == 0 and 'Traceback' not in err, err
    assert out.startswith(f'stopped by {sig.name} after')
