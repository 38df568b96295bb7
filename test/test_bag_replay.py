"""`fmfc bag replay`: a recorded run's inputs through a position controller in process,
bit for bit with the recorded commands through the controller that flew it; and the
documented over-DDS replay into a position controller node of its own."""
import json
import math
import os
import signal
import struct
import subprocess
import sys

import pytest
from sensor_msgs.msg import JointState

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.offline.replay import ReplayLoop, compare, default_output
from fmfc_ros.graph.node_types import merged_parameters
from fmfc_ros.model.samples import OdometrySample, ReferenceSample
from fmfc_ros.messages.wire import attitude_thrust_command, motor_speed_command
from fmfc_ros.messages.types import decoded
from graph_helpers import Probe, launch_command

NS = '/hummingbird'
COMMANDS, MOTORS = f'{NS}/command/attitude_thrust', f'{NS}/command/motor_speed'
DURATION_S = 3
RUN_ARGS = ('--trajectory', 'hover', '--scenario', 'wind', '--duration', str(DURATION_S))


def fmfc(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """recorded(controller) -> (run directory, launch's JSON): a 3 s lockstep take-off to
    a hover in wind, flown once per controller when first asked for."""
    from conftest import next_domain_id
    runs = {}

    def get(controller):
        if controller not in runs:
            out = tmp_path_factory.mktemp(f'replay-{controller}') / 'run'
            env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
            proc = subprocess.run(launch_command(out, '--controller', controller, *RUN_ARGS),
                                  capture_output=True, text=True, timeout=600, env=env)
            assert proc.returncode == 0, proc.stderr
            runs[controller] = (out, json.loads(proc.stdout.strip().splitlines()[-1]))
        return runs[controller]
    return get


def bits(values):
    return struct.pack(f'<{len(values)}d', *values)


def commands_by_stamp(bag):
    """Per stamp, the attitude/thrust command and the motor speeds in ``bag``, read with
    rclpy and the nodes' wire conversions (not the replay's decoders); a stamp seen twice
    must be an exact repeat (a latched publisher's)."""
    out = {COMMANDS: {}, MOTORS: {}}
    with BagReader(bag) as reader:
        for topic, _, msg in decoded(reader, {COMMANDS, MOTORS}):
            if topic == COMMANDS:
                c = attitude_thrust_command(msg)
                stamp, values = c.stamp_ns, (c.roll_rad, c.pitch_rad, c.yaw_rad, c.thrust_n)
            else:
                m = motor_speed_command(msg)
                stamp, values = m.stamp_ns, m.rotor_speed_rad_s
            assert bits(out[topic].setdefault(stamp, values)) == bits(values), (topic, stamp)
    return out


@pytest.mark.dds
@pytest.mark.parametrize('controller', ['fipd', 'ipd', 'fuzzy_pid'])
def test_replaying_a_bag_through_its_own_controller_gives_its_commands_bit_for_bit(
        recorded, tmp_path, controller):
    out, report = recorded(controller)
    replay = tmp_path / 'replay'
    result = fmfc('bag', 'replay', str(out / 'bag'), '--controller', controller, '--out',
                  str(replay), '--json')
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    original, replayed = commands_by_stamp(out / 'bag'), commands_by_stamp(replay)
    steps = DURATION_S * 100
    for topic in (COMMANDS, MOTORS):
        assert len(original[topic]) == steps and original[topic].keys() == replayed[topic].keys()
        for stamp, values in original[topic].items():
            assert bits(replayed[topic][stamp]) == bits(values), (topic, stamp)
    assert summary['attitude_thrust']['identical'] and summary['motor_speed']['identical']
    assert summary['attitude_thrust']['matched'] == steps and summary['refused_inputs'] == 0
    # Same thrust, same ground truth and references: the replay bag's metrics are the run's.
    metrics = json.loads(fmfc('bag', 'metrics', str(replay), '--json').stdout)
    assert (metrics['ise'], metrics['isci'], metrics['samples']) == \
        (report['ise'], report['isci'], report['samples'])


@pytest.mark.dds
def test_replaying_through_another_controller_keeps_the_recorded_ise_and_reports_the_differences(
        recorded, tmp_path):
    out, report = recorded('fipd')
    bag = out / 'bag'
    result = fmfc('bag', 'replay', str(bag), '--controller', 'ipd', '--json')
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    replay = default_output(bag, 'ipd')
    assert summary['out'] == str(replay) and replay.parent == bag.parent
    original, replayed = commands_by_stamp(bag), commands_by_stamp(replay)
    stamps = sorted(original[COMMANDS])
    assert sorted(replayed[COMMANDS]) == stamps
    thrust_diff = [replayed[COMMANDS][s][3] - original[COMMANDS][s][3] for s in stamps]
    channel = summary['attitude_thrust']['channels']['thrust']
    assert not summary['attitude_thrust']['identical'] and channel['max_abs'] > 0
    assert channel['max_abs'] == max(abs(d) for d in thrust_diff)
    assert channel['rms'] == pytest.approx(math.sqrt(sum(d * d for d in thrust_diff) / len(stamps)),
                                           rel=1e-12)
    assert (summary['attitude_thrust']['only_recorded'],
            summary['attitude_thrust']['only_replayed']) == (0, 0)
    # Open loop: the recorded flight's ISE, the replayed thrust's ISCI.
    metrics = json.loads(fmfc('bag', 'metrics', str(replay), '--json').stdout)
    assert metrics['ise'] == report['ise'] and metrics['isci'] != report['isci']
    assert metrics['isci'] == pytest.approx(
        sum(replayed[COMMANDS][s][3] ** 2 for s in stamps) * 0.01, rel=1e-12)
    assert 'open loop' in summary['note']
    text = fmfc('bag', 'replay', str(bag), '--controller', 'ipd', '--force').stdout
    assert "its ISE is the recorded flight's" in text and 'ISCI' in text
    # The replay bag is a bag like any other for plot and compare.
    plot = fmfc('bag', 'plot', str(bag), str(replay), '--out', str(tmp_path))
    assert plot.returncode == 0, plot.stderr
    assert len(list(tmp_path.glob('comparison_*.png'))) == 3
    rows = json.loads(fmfc('bag', 'compare', str(bag), str(replay), '--json').stdout)
    assert [r['controller'] for r in rows] == ['fipd', 'ipd'] and rows[0]['ise'] == rows[1]['ise']


@pytest.mark.dds
def test_replay_refuses_bad_requests_with_one_line_and_writes_nothing(recorded, tmp_path):
    out, _ = recorded('fipd')
    bag = out / 'bag'
    before = (bag / 'bag_0.mcap').read_bytes()
    existing = tmp_path / 'existing'
    existing.mkdir()
    cases = [
        (['--controller', 'pid_plus', '--out', str(tmp_path / 'a')],
         "'controller_type' = 'pid_plus' is not a known position controller; valid:"),
        (['--controller', 'ipd', '--out', str(existing)], 'exists; pass --force to overwrite it'),
        (['--controller', 'ipd', '--out', str(bag), '--force'], 'holds the bag being replayed'),
        (['--controller', 'ipd', '--out', str(out), '--force'], 'holds the bag being replayed'),
    ]
    for args, message in cases:
        result = fmfc('bag', 'replay', str(bag), *args)
        assert result.returncode == 2 and message in result.stderr, result.stderr
        assert 'Traceback' not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'a').exists() and list(existing.iterdir()) == []
    assert (bag / 'bag_0.mcap').read_bytes() == before


def test_replay_refuses_a_bag_without_the_controllers_parameters(tmp_path):
    from test_bag_play import make_bag
    bag = make_bag(tmp_path / 'small')
    result = fmfc('bag', 'replay', str(bag), '--controller', 'fipd')
    assert result.returncode == 2 and 'does not hold the parameters of its position_controller' \
        in result.stderr and 'Traceback' not in result.stderr
    assert not default_output(bag, 'fipd').exists()


def test_a_bag_recorded_before_a_parameter_existed_replays_with_its_default_and_says_so():
    """A bag keeps the parameters its nodes had; one added since (here the start wait and
    the mixer's bound) takes today's default, named in the replay's events."""
    from fmfc_ros.offline.replay import recorded_run
    position = merged_parameters('position_controller', 'hummingbird')
    attitude = merged_parameters('attitude_controller', 'hummingbird')
    today = (position.pop('wait_for_reference'), attitude.pop('mixer.max_collective_boost_fraction'))

    class OldBag:
        path = 'old.mcap'

        def run_configuration(self):
            return {'parameters/hummingbird/position_controller': dict(position),
                    'parameters/hummingbird/attitude_controller': dict(attitude), 'run': {}}

    run = recorded_run(OldBag())
    assert run.defaulted == {'position_controller': ['wait_for_reference'],
                             'attitude_controller': ['mixer.max_collective_boost_fraction']}
    assert (run.position['wait_for_reference'],
            run.attitude['mixer.max_collective_boost_fraction']) == today
    ReplayLoop(run.position, run.attitude, 'replay of old.mcap')   # builds: nothing missing


# -- the loop core (no bags, no DDS) ---------------------------------------------------------
def _loop():
    return ReplayLoop(merged_parameters('position_controller', 'hummingbird'),
                      merged_parameters('attitude_controller', 'hummingbird'), 'test')


def _odometry(stamp_ns, z=1.0):
    return OdometrySample(stamp_ns, (0.0, 0.0, z), (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)


def _reference(stamp_ns):
    zero = (0.0, 0.0, 0.0)
    return ReferenceSample(stamp_ns, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), zero, zero, zero, zero)


def test_an_odometry_sample_waits_until_the_references_cover_its_stamp():
    loop = _loop()
    assert loop.references([_reference(0)]) == []
    assert loop.odometry(_odometry(10_000_000)) == []          # only t = 0 is covered
    outputs = loop.references([_reference(10_000_000), _reference(20_000_000)])
    assert [(o.kind, o.stamp_ns) for o in outputs] == [
        ('attitude_thrust', 10_000_000), ('controller_state', 10_000_000),
        ('motor_speed', 10_000_000), ('attitude_state', 10_000_000)]


def test_exact_repeats_and_samples_between_control_instants_are_ignored():
    loop = _loop()
    loop.references([_reference(t) for t in range(0, 50_000_000, 10_000_000)])
    assert len(loop.odometry(_odometry(10_000_000))) == 4
    assert loop.odometry(_odometry(10_000_000)) == []          # a latched repeat
    assert loop.odometry(_odometry(15_000_000)) == []          # between control instants
    assert loop.refused == 0
    assert loop.odometry(_odometry(10_000_000, z=2.0)) == []   # not newer: refused
    assert loop.refused == 1


def test_at_the_end_a_sample_still_waiting_is_processed_with_the_reference_in_force():
    loop = _loop()
    loop.references([_reference(0)])
    assert loop.odometry(_odometry(10_000_000)) == []
    outputs = loop.finish()
    assert outputs[0].kind == 'attitude_thrust' and outputs[0].stamp_ns == 10_000_000
    assert any('no reference for t = 0.010 s in time' in e.message for e in loop.drain_events())


def commanded(outputs):
    return [o.stamp_ns for o in outputs if o.kind == 'attitude_thrust']


def test_samples_that_overtook_their_references_are_each_processed_in_order():
    """The recorder got t = 0.02 s's odometry before t = 0.01 s's reference (as in a
    bag from a loaded machine, CI): both instants are flown, in order."""
    loop = _loop()
    loop.references([_reference(0)])
    assert loop.odometry(_odometry(10_000_000)) == []
    assert loop.odometry(_odometry(20_000_000)) == []
    outputs = loop.references([_reference(10_000_000)])
    assert commanded(outputs) == [10_000_000]
    outputs += loop.references([_reference(20_000_000), _reference(30_000_000)])
    assert commanded(outputs) == [10_000_000, 20_000_000]
    assert loop.refused == 0


def test_queued_samples_ignore_repeats_refuse_older_ones_and_are_flown_at_the_end():
    loop = _loop()
    loop.references([_reference(0)])
    for stamp in (10_000_000, 20_000_000, 20_000_000, 30_000_000):   # one latched repeat
        assert loop.odometry(_odometry(stamp)) == []
    assert loop.refused == 0 and len(loop.pairing.queued) == 2
    assert loop.odometry(_odometry(20_000_000, z=2.0)) == []          # not newer
    assert loop.refused == 1
    assert commanded(loop.finish()) == [10_000_000, 20_000_000, 30_000_000]
    assert not loop.pairing.queued and loop.pairing.pending is None


def test_compare_matches_by_stamp_and_counts_the_stamps_of_one_side():
    result = compare({0: (1.0, 2.0), 10: (1.0, 2.0), 20: (0.0, 0.0)},
                     {10: (1.0, 5.0), 20: (0.0, -0.0), 30: (1.0, 1.0)}, ('a', 'b'))
    assert (result.matched, result.only_recorded, result.only_replayed) == (2, 1, 1)
    assert [(c.name, c.rms, c.max_abs) for c in result.channels] == [
        ('a', 0.0, 0.0), ('b', math.sqrt(9.0 / 2), 3.0)]
    assert not result.identical
    same = compare({0: (0.0,)}, {0: (0.0,)}, ('a',))
    assert same.identical and not compare({0: (0.0,)}, {0: (-0.0,)}, ('a',)).identical


# -- over DDS into a position controller node ------------------------------------------------
@pytest.mark.dds
def test_a_bag_played_into_a_position_controller_node_gives_the_recorded_commands(
        recorded, ros_domain):
    out, _ = recorded('fipd')
    bag = out / 'bag'
    original = commands_by_stamp(bag)[COMMANDS]
    with BagReader(bag) as reader:
        recorded_params = reader.run_configuration()[f'parameters{NS}/position_controller']
    # The node alone, with its package defaults, has the recorded run's parameters.
    assert {k: v for k, v in recorded_params.items() if k != 'use_sim_time'} == \
        merged_parameters('position_controller', 'hummingbird')
    probe = Probe('replay_probe')
    received = probe.subscribe(JointState, COMMANDS)           # default QoS: volatile
    # One parameter differs from the recording: the odometry failsafe's threshold. In the
    # lockstep recording the simulator ticked /clock only after each command; the player
    # ticks it on its own schedule, and on a loaded machine the controller's odometry was
    # once seen 0.5 s of sim time behind its /clock (failsafe.stale_after_s), so the
    # failsafe took over. Only the failsafe reads the threshold. And its histories hold
    # the whole bag (qos.depth: 300 odometry samples and commands; the default 100 is 1 s
    # of them): once, at load average 6 on 2 cores, a stretch of commands from 1.2 s on
    # never reached the probe, a keep-last history (the controller's input or output)
    # having dropped what a starved process had not taken yet. Reliable delivery with
    # histories that hold everything loses nothing, however slow a process is.
    controller = subprocess.Popen(
        [sys.executable, '-m', 'fmfc_ros.cli', 'run', 'position_controller', '--ros-args',
         '-r', '__ns:=/hummingbird', '-p', 'use_sim_time:=true',
         '-p', 'failsafe.stale_after_s:=30.0', '-p', 'qos.depth:=10000'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert probe.spin_until(lambda: probe.node.count_publishers(COMMANDS) > 0, 120)
        play = subprocess.Popen(
            [sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'play', str(bag), '--clock',
             '--topics', 'odometry_sensor1/odometry', 'command/trajectory',
             '--wait-for-subscribers', '60', '--wait-for', '/hummingbird/position_controller'],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stamps = set(original)
        probe.spin_until(lambda: play.poll() is not None, 300)
        probe.spin_until(lambda: stamps <= {attitude_thrust_command(m).stamp_ns
                                            for m in received}, 30)
        probe.drain([received], quiet_s=0.5)
        play_out, play_err = play.communicate(timeout=30)
        assert play.returncode == 0, play_err
        controller.send_signal(signal.SIGINT)
        _, controller_err = controller.communicate(timeout=60)
    finally:
        if controller.poll() is None:
            controller.kill()
        probe.close()
    assert controller.returncode == 0, controller_err
    replayed = {}
    for msg in received:
        c = attitude_thrust_command(msg)
        values = (c.roll_rad, c.pitch_rad, c.yaw_rad, c.thrust_n)
        assert bits(replayed.setdefault(c.stamp_ns, values)) == bits(values), c.stamp_ns
    # Every recorded stamp, every command bit for bit: the player started once its
    # writers had matched the controller's readers (nothing lost to the volatile
    # inputs), each odometry sample found the reference of its stamp (played ahead of
    # it, as recorded; the controller would have waited input_timeout_s for it), and
    # the controller computes what it computed in the graph.
    assert replayed.keys() == original.keys()
    different = [s for s in original if bits(replayed[s]) != bits(original[s])]
    assert different == []
