"""The node graph over Fast DDS: real processes, localhost only, one domain per test."""
import json
import math
import signal
import subprocess
import sys

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from fmfc_ros.messages.types import message_class
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.engine.flight import simulate
from graph_helpers import ParameterClient, Probe, launch_command, run_graph

pytestmark = pytest.mark.dds


# FiPD over the whole square (README's headline figure); the others over its first 20 s
# (take-off and two legs: every code path of the loop, in less time).
@pytest.mark.parametrize('controller, duration_s', [('fipd', 50.0), ('ipd', 20.0),
                                                    ('fuzzy_pid', 20.0)])
def test_lockstep_graph_gives_the_engines_ise_and_isci(ros_domain, tmp_path, controller,
                                                       duration_s):
    report = run_graph(tmp_path / 'run', '--controller', controller,
                       '--duration', str(duration_s))
    engine = simulate(RunSpec(controller=controller, duration_s=duration_s)).summary().as_dict()
    assert set(engine) <= set(report)  # the same keys as fmfc simulate --json
    steps = round(duration_s * 100)
    assert report['samples'] == engine['samples'] == steps
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    assert report['max_abs_error_m'] == engine['max_abs_error_m']
    stats = json.loads((tmp_path / 'run' / 'sim_stats.json').read_text())
    assert stats['steps'] == steps and stats['command_timeouts'] == 0


def test_a_hexacopter_over_the_graph_equals_the_engine_bit_for_bit(ros_domain, tmp_path):
    """fmfc launch --vehicle firefly: six rotors on command/motor_speed, the bag and the
    summary say so, and lockstep gives the engine's numbers."""
    from fmfc_ros.bag.reader import BagReader
    from fmfc_ros.messages import cdr
    report = run_graph(tmp_path / 'run', '--vehicle', 'firefly', '--duration', '20')
    engine = simulate(RunSpec(vehicle='firefly', duration_s=20.0)).summary().as_dict()
    assert report['vehicle'] == engine['vehicle'] == 'firefly'
    assert report['samples'] == engine['samples'] == 2000
    assert (report['ise'], report['isci'], report['max_abs_error_m']) == (
        engine['ise'], engine['isci'], engine['max_abs_error_m'])
    reader = BagReader(report['bag'])
    motors = [cdr.decode_motor_speed(data, 6) for topic, _, data in
              reader.messages({'/hummingbird/command/motor_speed'})]
    assert len(motors) >= 2000 and max(max(m.rotor_speed_rad_s) for m in motors) > 0.0
    # The bag's own parameters name the airframe: replayed through the same controller,
    # its six-rotor commands come out bit for bit.
    from fmfc_ros.offline.replay import replay_bag
    replayed = replay_bag(report['bag'], 'fipd', tmp_path / 'replay')
    assert replayed.motor_speed.identical and replayed.motor_speed.matched >= 2000
    assert [c.name for c in replayed.motor_speed.channels] == [f'rotor_{i}' for i in range(6)]


def test_single_threaded_executor_gives_the_same_numbers(ros_domain, tmp_path, monkeypatch):
    monkeypatch.setenv('FMFC_EXECUTOR', 'single')
    report = run_graph(tmp_path / 'run', '--duration', '8')
    engine = simulate(RunSpec(duration_s=8.0)).summary().as_dict()
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])


def test_faster_odometry_keeps_lockstep_equal_to_the_engine_and_the_recorder_complete(
        ros_domain, tmp_path):
    args = ('--duration', '10', '--noise', '--seed', '3', '--set',
            'sim_node.odometry_rate_multiplier=10')
    report = run_graph(tmp_path / 'run', *args)
    engine = simulate(RunSpec(duration_s=10.0, overrides={'sim_node': {
        'odometry_rate_multiplier': 10, 'odometry_noise.enabled': True,
        'odometry_noise.seed': 3}})).summary().as_dict()
    assert (report['ise'], report['isci']) == (engine['ise'], engine['isci'])
    stats = json.loads((tmp_path / 'run' / 'sim_stats.json').read_text())
    assert stats['published']['/hummingbird/ground_truth/odometry'] == 10_000
    assert report['dropped'] == {}


def test_two_lockstep_runs_give_identical_numbers_forked_or_exec(ros_domain, tmp_path):
    """Lockstep is deterministic, and the nodes forked from the launcher (fmfc launch's
    default, fmfc_ros.runtime.fork) fly as the console scripts do."""
    args = ('--scenario', 'wind', '--noise', '--seed', '4', '--duration', '5')
    a = run_graph(tmp_path / 'a', *args, '--spawn', 'exec')
    b = run_graph(tmp_path / 'b', *args)
    for key in ('ise', 'isci', 'rms_error_m', 'max_abs_error_m', 'samples'):
        assert a[key] == b[key], key
    for run, how in (('a', 'exec'), ('b', 'forked')):
        started = [line for line in (tmp_path / run / 'launch.log').read_text().splitlines()
                   if line.startswith('[launch] started ')]
        assert len(started) == 5 and all(line.endswith(f', {how})') for line in started), started


#: The soak trajectory (take-off to 1 m, hover, from 20 s 2 m laps at 1 m, never landing):
#: 90 s leave the swap, asked for at t = 25 s (after the first leg, on which FiPD's gains
#: move), up to 55 s of sim time to land with 10 s of flight after it. On the square (landing at 40 s) a loaded machine's requests took up
#: to 13 s of sim time to reach the controller (lockstep flies on meanwhile): the swap
#: landed at 31.6 s, too late for the checks.
SWAP_RUN_S = 90
SWAP_ASKED_S = 25


def test_runtime_swap_fipd_to_ipd_is_bumpless_and_invalid_types_are_refused(ros_domain, tmp_path):
    probe = Probe()
    commands, states = [], []
    try:
        # Keep-last 1: the probe's view of the clock is the newest tick, however far behind
        # its executor falls (with every tick queued it saw t = 18 s when the flight was at
        # 35 s, on a loaded machine, and the swap landed too late for the checks).
        clock = probe.subscribe(Clock, '/clock', depth=1, repeats=True)
        # The swap is asked for once the probe sees t = SWAP_ASKED_S. The lockstep flight runs as
        # fast as DDS allows, so the probe stays light until then (its view of /clock lagged
        # by seconds while it also took every command and state: the swap then landed
        # after the end), and where the swap landed is read from the data. The commands
        # and states are subscribed afterwards: the controller keeps the whole run in its
        # (transient-local) history, which latched subscriptions receive in full.
        launch = subprocess.Popen(launch_command(tmp_path / 'run', '--trajectory', 'soak',
                                                 '--duration', str(SWAP_RUN_S), '--set',
                                                 f'position_controller.qos.depth={SWAP_RUN_S * 100}'),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            parameters = ParameterClient(probe)        # found now, not at the swap's time
            # The refusals first (they change nothing and need no particular time), the
            # swap alone once t = SWAP_ASKED_S.
            refused = parameters.set('controller_type', 'lqr')
            out_of_range = parameters.set('limits.max_tilt_rad', 5.0)
            wrong_type = parameters.set('limits.max_tilt_rad', 'steep')
            bad_failsafe = parameters.set('failsafe.descent_rate_m_s', -1.0)
            kept = parameters.get(['limits.max_tilt_rad', 'failsafe.descent_rate_m_s'])
            assert probe.spin_until(lambda: clock and clock[-1].clock.sec >= SWAP_ASKED_S, 120.0)
            accepted = parameters.set('controller_type', 'ipd')
            commands = probe.subscribe(JointState, '/hummingbird/command/attitude_thrust',
                                       latched=True)
            states = probe.subscribe(JointState, '/hummingbird/position_controller/state',
                                     latched=True)
            # Keep reading while the run goes on: a reader that stops taking samples makes
            # the writers' keep-last histories drop them.
            assert probe.spin_until(lambda: launch.poll() is not None, 300.0)
            out, err = launch.communicate(timeout=30)
        finally:
            if launch.poll() is None:
                launch.kill()
        assert launch.returncode == 0, err
        report = json.loads(out.strip().splitlines()[-1])
    finally:
        probe.drain([commands, states])
        probe.close()
    assert not refused.successful
    assert "'lqr'" in refused.reason and 'fipd, ipd, fuzzy_pid' in refused.reason
    for result, fragment in ((out_of_range, 'limits.max_tilt_rad'), (wrong_type, 'type'),
                             (bad_failsafe, 'failsafe.descent_rate_m_s')):
        assert not result.successful and fragment in result.reason, result.reason
    assert [v.double_value for v in kept] == [0.6, 0.5]   # the old values stay
    assert accepted.successful, accepted.reason
    steps = SWAP_RUN_S * 100
    thrust = [m.position[3] for m in commands]
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in commands]
    assert len(thrust) == steps and stamps == sorted(stamps)
    # The swap happened: iPD's fixed Table 4 gain replaces FiPD's scheduled one, from the
    # step ``swap`` on (not before the probe saw t = SWAP_ASKED_S; early enough for 10 s of
    # flight after it).
    kp_x = [dict(zip(m.name, m.position))['kp_x'] for m in states]
    assert len(kp_x) == steps
    swap = steps
    while swap > 0 and kp_x[swap - 1] == 0.65:
        swap -= 1
    asked = SWAP_ASKED_S * 100
    assert asked <= swap <= steps - 1000, swap
    assert any(abs(k - 0.65) > 1e-3 for k in kp_x[700:swap])
    jumps = [abs(b - a) for a, b in zip(thrust[1000:-1], thrust[1001:])]
    # docs/control.md: the swap is bumpless to within 0.05 N per step; tracking goes on.
    assert max(jumps) < 0.3  # includes the trajectory's own legs
    # From the request (before the swap) to 6 s after the swap.
    swap_window = [abs(b - a) for a, b in zip(thrust[asked:swap + 600], thrust[asked + 1:swap + 601])]
    assert max(swap_window) < 0.05, swap
    assert max(report['max_abs_error_m']) < 0.5


EXPECTED_TOPICS = {
    'sim_node': ({'/clock': 'rosgraph_msgs/msg/Clock',
                  '/hummingbird/odometry_sensor1/odometry': 'nav_msgs/msg/Odometry',
                  '/hummingbird/ground_truth/odometry': 'nav_msgs/msg/Odometry',
                  '/hummingbird/wind_speed': 'geometry_msgs/msg/Vector3Stamped'},
                 {'/hummingbird/command/motor_speed': 'sensor_msgs/msg/JointState'}),
    'trajectory_generator': (
        {'/hummingbird/command/trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory'},
        {'/clock': 'rosgraph_msgs/msg/Clock'}),
    'position_controller': (
        {'/hummingbird/command/attitude_thrust': 'sensor_msgs/msg/JointState',
         '/hummingbird/position_controller/state': 'sensor_msgs/msg/JointState'},
        {'/hummingbird/odometry_sensor1/odometry': 'nav_msgs/msg/Odometry',
         '/hummingbird/command/trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
         '/hummingbird/command/pose': 'geometry_msgs/msg/PoseStamped'}),
    'attitude_controller': (
        {'/hummingbird/command/motor_speed': 'sensor_msgs/msg/JointState',
         '/hummingbird/attitude_controller/state': 'sensor_msgs/msg/JointState'},
        {'/hummingbird/command/attitude_thrust': 'sensor_msgs/msg/JointState',
         '/hummingbird/odometry_sensor1/odometry': 'nav_msgs/msg/Odometry'}),
    'metrics_recorder': (
        {'/hummingbird/metrics': 'diagnostic_msgs/msg/DiagnosticArray'},
        {'/hummingbird/ground_truth/odometry': 'nav_msgs/msg/Odometry',
         '/hummingbird/command/trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
         '/hummingbird/command/attitude_thrust': 'sensor_msgs/msg/JointState',
         '/hummingbird/command/pose': 'geometry_msgs/msg/PoseStamped'}),
}


@pytest.mark.parametrize('name', sorted(EXPECTED_TOPICS))
def test_each_node_runs_alone_shows_its_topics_and_stops_on_sigint(ros_domain, name):
    node = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run', name, '--ros-args',
                             '-r', '__ns:=/hummingbird'], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    probe = Probe()
    try:
        publishers, subscriptions = EXPECTED_TOPICS[name]
        # A peer with ROS's default QoS (reliable, volatile, depth 10) publishes each of the
        # node's inputs: every one must match the node's subscription.
        peers = {topic: probe.node.create_publisher(message_class(type_name), topic, 10)
                 for topic, type_name in subscriptions.items()}

        def topics(kind):
            getter = (probe.node.get_publisher_names_and_types_by_node if kind == 'pub'
                      else probe.node.get_subscriber_names_and_types_by_node)
            try:
                return {t: types[0] for t, types in getter(name, '/hummingbird')}
            except Exception:  # noqa: BLE001 - the node is not discovered yet
                return {}

        def shown():
            pubs, subs = topics('pub'), topics('sub')
            return (all(pubs.get(t) == ty for t, ty in publishers.items())
                    and all(subs.get(t) == ty for t, ty in subscriptions.items()))
        assert probe.spin_until(shown, 60.0), (topics('pub'), topics('sub'))
        assert probe.spin_until(lambda: all(p.get_subscription_count() > 0
                                            for p in peers.values()), 30.0), \
            {t: p.get_subscription_count() for t, p in peers.items()}
        node.send_signal(signal.SIGINT)
        out, err = node.communicate(timeout=30)
    finally:
        if node.poll() is None:
            node.kill()
        probe.close()
    assert node.returncode == 0, err
    assert 'Traceback' not in err


def test_a_lockstep_start_that_times_out_says_which_participants_are_not_in_the_graph(
        ros_domain):
    """A node that never came up (stuck starting, crashed) is told from one whose start
    handshake did not complete, and that from one that says what it waits for: here a
    participant that does not exist, a probe node of that name that never announces itself,
    and one that reports, as a position controller does, an input with no publisher."""
    from std_msgs.msg import String
    probe, waiting = Probe('silent'), Probe('waiting')
    try:
        report = waiting.node.create_publisher(String, '/hummingbird/lockstep/ready', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        not_ready = String(data=json.dumps({
            'node': '/hummingbird/waiting', 'ready': False,
            'waiting_for': ['a publisher of /hummingbird/relay/odometry']}))
        sim = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run', 'sim_node',
                                '--ros-args', '-r', '__ns:=/hummingbird', '-p',
                                'lockstep.participants:=[ghost, silent, waiting]', '-p',
                                'lockstep.start_timeout_s:=3.0'],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while sim.poll() is None:   # sent again and again: the simulator's reader is volatile
            report.publish(not_ready)
            probe.executor.spin_once(timeout_sec=0.05)
            waiting.executor.spin_once(timeout_sec=0.05)
        _, err = sim.communicate(timeout=30)
    finally:
        probe.close()
        waiting.close()
    assert sim.returncode == 1, err
    assert ('no ready announcement from ghost (not in the graph), silent (in the graph, no '
            'report received; no report publisher of it is discovered), waiting (in the graph, '
            'waiting for a publisher of '
            '/hummingbird/relay/odometry) within 3 s') in err, err


def test_a_participant_that_is_not_ready_reports_what_it_waits_for():
    from fmfc_ros.runtime.handshake import Report, waiting_for
    waits = waiting_for(['/a/odometry', '/a/trajectory'], 'a first reference (wait_for_reference)')
    assert waits == ('a publisher of /a/odometry', 'a publisher of /a/trajectory',
                     'a first reference (wait_for_reference)')
    assert waiting_for([], None) == ()
    report = Report('/a/position_controller', False, {'/a/odometry': 1}, {}, waits)
    assert Report.from_json(report.to_json()) == report
    # An older report without the field still parses (a node of an earlier version).
    assert Report.from_json('{"node": "/a/n", "ready": false}').waiting_for == ()


def test_messages_the_recorder_did_not_receive_are_reported_as_dropped():
    """The run's `dropped` is published (sim_stats) minus received (recorder) per topic
    (how fast a machine must be to drop none is benchmarks/bench_recorder.py's part 4)."""
    from fmfc_ros.runtime.graph_run import dropped_messages
    summary = {'topics': {'/a': {'received': 5000, 'recorded': 5000},
                          '/b': {'received': 4980, 'recorded': 4980}}}
    stats = {'published': {'/a': 5000, '/b': 5000, '/clock': 5000}}
    assert dropped_messages(summary, stats) == {'/b': 20}
    assert dropped_messages(summary, {'published': {'/a': 5000}}) == {}


def test_realtime_mode_hovers_for_10_s(ros_domain, tmp_path):
    report = run_graph(tmp_path / 'run', '--mode', 'realtime', '--trajectory', 'hover',
                       '--duration', '10')
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    stats = json.loads((tmp_path / 'run' / 'sim_stats.json').read_text())
    assert report['sim_s'] == pytest.approx(10.0, abs=0.05)
    assert math.dist(summary['final_position_m'], summary['final_reference_m']) < 0.05
    assert stats['mode'] == 'realtime' and stats['steps'] == 1000


def test_best_effort_odometry_reception_keeps_lockstep_equal_to_the_engine(ros_domain, tmp_path):
    """qos.odometry_reliability: best_effort on both controllers (as for a sensor-data
    publisher): a sample lost on the way would be sent again by sim_node
    (lockstep.resend_after_s), so the run stays the engine's, bit for bit."""
    report = run_graph(tmp_path / 'run', '--duration', '10',
                       '--set', 'position_controller.qos.odometry_reliability=best_effort',
                       '--set', 'attitude_controller.qos.odometry_reliability=best_effort')
    engine = simulate(RunSpec(duration_s=10.0)).summary()
    assert (report['ise'], report['isci']) == (engine.ise, engine.isci)


def test_a_sensor_data_odometry_publisher_reaches_a_best_effort_controller_only(ros_domain):
    """A best-effort publisher (rclpy's qos_profile_sensor_data) matches no reliable
    subscription; with qos.odometry_reliability:=best_effort it does."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    probe = Probe()
    try:
        sensor = probe.node.create_publisher(Odometry, '/hummingbird/odometry_sensor1/odometry',
                                             qos_profile_sensor_data)
        counts = {}
        for reliability in ('reliable', 'best_effort'):
            node = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run',
                                     'attitude_controller', '--ros-args', '-r', '__ns:=/hummingbird',
                                     '-p', f'qos.odometry_reliability:={reliability}'],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                up = probe.spin_until(lambda: probe.node.count_subscribers(
                    '/hummingbird/odometry_sensor1/odometry') > 0, 60.0)
                probe.spin_until(lambda: sensor.get_subscription_count() > 0, 3.0)
                counts[reliability] = (up, sensor.get_subscription_count())
            finally:
                node.send_signal(signal.SIGINT)
                node.communicate(timeout=30)
            probe.spin_until(lambda: probe.node.count_subscribers(
                '/hummingbird/odometry_sensor1/odometry') == 0, 30.0)
    finally:
        probe.close()
    assert counts == {'reliable': (True, 0), 'best_effort': (True, 1)}
