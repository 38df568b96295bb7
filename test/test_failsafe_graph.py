"""Failsafes over DDS, in real time: odometry lost at the position controller, the position
controller SIGKILLed and restarted, the vehicle leaving the geofence."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from fmfc_ros.cli import build_parser, prepare_graph_run, prepare_run_directory
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.flight import simulate
from fmfc_ros.runtime.graph_run import GraphRunError, scheduling_prefixes
from fmfc_ros.messages.wire import from_time
from graph_helpers import Probe, launch_command

pytestmark = pytest.mark.dds
NS = '/hummingbird'
DESCENT_RATE_M_S = 0.5     # failsafe.descent_rate_m_s in config/controllers.yaml
HOVER_HEIGHT_M = 1.0       # the soak trajectory's height (config/trajectories.yaml)
# The soak trajectory with its laps moved past the end of these runs: a smooth take-off
# and a hover only, since real-time flight of the laps is not reliable on a 2-core
# machine (docs/graph.md, "Time") and these tests are about the failsafes.
HOVER_ONLY_OVERRIDES = {'trajectories.soak.times_s': [2.0, 100.0, 105.0, 110.0, 115.0],
                        'trajectories.soak.repeat_from_s': 100.0}
HOVER_ONLY = tuple(arg for name, value in HOVER_ONLY_OVERRIDES.items()
                   for arg in ('--set', f'trajectory_generator.{name}={value}'))


def graph_run(out, *argv):
    """`fmfc launch --quiet ARGV` started in this process (its GraphRun)."""
    args = build_parser().parse_args(['launch', '--out', str(out), '--quiet', *argv])
    prepare_run_directory(out, False)
    run = prepare_graph_run(args, out, quiet=True, keep_lines=True)
    run.start()
    return run


def start_graph(out, *argv):
    run = graph_run(out, *argv)
    return run.processes, run.summary_path


def realtime_loop_prefix() -> list[str]:
    """The command prefix `fmfc launch --mode realtime` gives the loop nodes (chrt --fifo N,
    or nothing where that is refused): a relay inside the loop must run as they do, or the
    loop nodes above it starve it and the controller's odometry goes stale on its own."""
    return scheduling_prefixes('realtime', build_parser().parse_args(
        ['launch', '--mode', 'realtime']).rt_priority)['loop_prefix'].split()


def stamp_s(msg) -> float:
    return from_time(msg.header.stamp) / 1e9


def named(msg: JointState, name: str) -> float:
    return msg.position[list(msg.name).index(name)]


def lines_of(processes, node: str, text: str) -> list[str]:
    return [line for line in processes.lines if line.startswith(f'[{node}]') and text in line]


def bag_messages(summary_path, topics) -> dict[str, list]:
    """Every message of ``topics`` in the run's bag, read with an independent reader."""
    from rosbags.highlevel import AnyReader
    bag = Path(json.loads(summary_path.read_text())['bag'])
    out = {t: [] for t in topics}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)   # every message must parse
            if connection.topic in out:
                out[connection.topic].append(msg)
    return out


def rb_stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def rb_named(msg, name: str) -> float:
    return float(msg.position[list(msg.name).index(name)])


def kill_in_lockstep(processes, probe, key: str):
    """SIGKILL the node ``key`` of a lockstep run, wait for the simulator to stop and close
    ``probe``; the run's LaunchResult and the simulator's 'gone from the graph' lines."""
    try:
        os.killpg(processes.nodes[key].process.pid, signal.SIGKILL)
        assert probe.spin_until(lambda: processes.required().process.poll() is not None, 60.0)
    finally:
        probe.close()
        result = processes.wait(timeout_s=60.0)
    assert result.exit_codes['sim_node'] == 1
    return result, lines_of(processes, 'sim_node', 'gone from the graph')


def wait_for_clock(probe, clock, t_s: float, timeout_s: float) -> bool:
    return probe.spin_until(lambda: clock and clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9 >= t_s,
                            timeout_s)


def test_position_controller_without_odometry_descends_level_and_resumes(ros_domain, tmp_path):
    # The soak trajectory climbs smoothly to 1 m by 7 s and hovers until 20 s (a step to
    # 1 m, like the hover trajectory's, makes FiPD's vertical gain saturate).
    t_block, t_release = 10.0, 11.5   # sim time: the position controller's odometry link fails
    relay = subprocess.Popen([*realtime_loop_prefix(), sys.executable,
                              str(Path(__file__).with_name('odometry_relay.py')),
                              f'{NS}/odometry_sensor1/odometry', f'{NS}/relay/odometry',
                              str(t_block), str(t_release)])
    try:
        processes, summary_path = start_graph(
            tmp_path / 'run', '--mode', 'realtime', '--trajectory', 'soak', '--duration', '19',
            '--set', 'position_controller.topics.odometry=relay/odometry', *HOVER_ONLY)
        result = processes.wait(timeout_s=180.0)
    finally:
        relay.terminate()
        relay.wait(timeout=10)
    assert result.ok, result.lines[-30:]
    topics = bag_messages(summary_path, [f'{NS}/command/attitude_thrust',
                                         f'{NS}/position_controller/state',
                                         f'{NS}/ground_truth/odometry'])
    commands = topics[f'{NS}/command/attitude_thrust']
    states = topics[f'{NS}/position_controller/state']
    truth = topics[f'{NS}/ground_truth/odometry']

    hover = [rb_named(c, 'thrust') for c in commands if t_block - 2.0 <= rb_stamp_s(c) < t_block]
    hover_thrust = sum(hover) / len(hover)
    during = [c for c in commands if t_block + 0.6 <= rb_stamp_s(c) < t_release - 0.01]
    assert len(during) >= 45   # about one per control period (a late tick may be skipped)
    for c in during:
        assert rb_named(c, 'roll') == 0.0 and rb_named(c, 'pitch') == 0.0
        assert 0.85 * hover_thrust <= rb_named(c, 'thrust') <= 1.05 * hover_thrust
    flags = [(rb_stamp_s(m), rb_named(m, 'failsafe')) for m in states]
    early = [t for t, v in flags if t < t_block and v != 0.0]
    assert not early, (f'failsafe engaged before the link failed, at t = {early[:3]} s',
                       lines_of(processes, 'position_controller', 'odometry'))
    assert all(v == 1.0 for t, v in flags if t_block + 0.6 <= t < t_release - 0.01)
    assert all(v == 0.0 for t, v in flags if t > t_release + 0.3)
    # Descending at the failsafe's rate when the odometry came back; at the hover at the end.
    near_release = [m.twist.twist.linear.z for m in truth if t_release - 0.3 <= rb_stamp_s(m) < t_release]
    assert sum(near_release) / len(near_release) == pytest.approx(-DESCENT_RATE_M_S, abs=0.2)
    assert abs(truth[-1].pose.pose.position.z - HOVER_HEIGHT_M) < 0.1
    assert len(lines_of(processes, 'position_controller', 'odometry stale')) == 1
    assert len(lines_of(processes, 'position_controller', 'odometry back')) == 1

    # The engine flies the same outage in-process (fmfc simulate --odometry-outage 10:11.5)
    # and agrees: the failsafe engages at the same control instant (the graph's real-time
    # ticks may come a period late), with the same thrust, and the vehicle has lost the
    # same height when the odometry returns. (Real time adds the loop's delay, a few ms,
    # which the engine does not fly: hence the tolerances, not bits.)
    engine = simulate(RunSpec(trajectory='soak', duration_s=19.0, record=True,
                              odometry_outages=((t_block, t_release),),
                              overrides={'trajectory_generator': HOVER_ONLY_OVERRIDES}))
    e = engine.series
    engine_on = e['t_s'][e['failsafe'] == 1.0][0]
    graph_on = min(t for t, v in flags if v == 1.0)
    assert engine_on == pytest.approx(t_block + 0.5, abs=0.011)
    assert graph_on == pytest.approx(engine_on, abs=0.021)
    engine_thrust = e['thrust_n'][(e['t_s'] >= t_block + 0.6) & (e['t_s'] < t_release - 0.01)]
    graph_thrust = [rb_named(c, 'thrust') for c in during]
    assert sum(graph_thrust) / len(graph_thrust) == pytest.approx(engine_thrust.mean(), rel=0.03)
    engine_z = float(e['z_m'][e['t_s'] >= t_release - 1e-9][0])
    graph_z = next(m.pose.pose.position.z for m in truth if rb_stamp_s(m) >= t_release - 1e-9)
    assert graph_z == pytest.approx(engine_z, abs=0.05)


def test_killed_position_controller_the_vehicle_lands_and_a_restart_resumes(ros_domain, tmp_path):
    from rosgraph_msgs.msg import Clock
    processes, summary_path = start_graph(
        tmp_path / 'run', '--mode', 'realtime', '--trajectory', 'soak', '--duration', '26',
        *HOVER_ONLY)
    probe = Probe()
    try:
        clock = probe.subscribe(Clock, '/clock', depth=10)

        def now_s() -> float:
            return clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9 if clock else -1.0
        assert wait_for_clock(probe, clock, 9.0, 120.0), processes.lines[-20:]
        victim = processes.nodes['position_controller']
        os.killpg(victim.process.pid, signal.SIGKILL)
        assert wait_for_clock(probe, clock, now_s() + 4.0, 30.0)
        processes.start_node(victim.launch)
    finally:
        probe.close()
    result = processes.wait(timeout_s=120.0)
    assert victim.process.wait(timeout=10) == -signal.SIGKILL
    assert 'sim_node' not in result.failed, result.lines[-30:]   # its flight ran to the end
    topics = bag_messages(summary_path, [f'{NS}/attitude_controller/state',
                                         f'{NS}/command/motor_speed', f'{NS}/ground_truth/odometry',
                                         f'{NS}/position_controller/state'])
    states = topics[f'{NS}/attitude_controller/state']
    truth = topics[f'{NS}/ground_truth/odometry']
    flags = [(rb_stamp_s(s), rb_named(s, 'failsafe')) for s in states]
    # The instants that count are the recorded ones, not the probe's view of the clock
    # (which lags the simulator's by what the load makes it): the victim's last state and
    # the restarted controller's first bound the gap in the controller's stamps.
    controller_stamps = sorted(rb_stamp_s(m) for m in topics[f'{NS}/position_controller/state'])
    gaps = [(b - a, a, b) for a, b in zip(controller_stamps, controller_stamps[1:])]
    gap_s, t_last, t_back = max(gaps)
    assert gap_s > 3.0 and t_last > 8.5, (gap_s, t_last, t_back)
    attitude = node_parameters(RunSpec())['attitude_controller']
    stale_after_s = attitude['failsafe.stale_after_s']
    # Two control periods either side: the victim's last command may be one step before
    # or after its last state (killed between the two publications).
    margin_s = 2.0 / attitude['loop.control_rate_hz']
    assert all(v == 0.0 for t, v in flags if t <= t_last + stale_after_s - margin_s)
    assert all(v == 1.0 for t, v in flags
               if t_last + stale_after_s + margin_s <= t < t_back - margin_s)
    assert flags[-1][1] == 0.0
    # The controlled descent: level, at the failsafe's rate, then the rotors stop on the ground.
    window = [m for m in truth if t_last + 1.3 <= rb_stamp_s(m) <= t_last + 1.8]
    vz = sorted(m.twist.twist.linear.z for m in window)
    assert vz[len(vz) // 2] == pytest.approx(-DESCENT_RATE_M_S, abs=0.15)
    for m in window:
        q = m.pose.pose.orientation
        assert 1.0 - 2.0 * (q.x * q.x + q.y * q.y) > math.cos(0.1)   # within 0.1 rad of level
    stopped = [m for m in topics[f'{NS}/command/motor_speed']
               if t_last < rb_stamp_s(m) < t_back and not any(m.velocity)]
    assert stopped, 'the rotors never stopped after the descent'
    # On the ground when the controller came back: the last ground truth recorded before
    # it, after the descent's time. Not the sample at t_back itself: in real time a
    # recorder starved past the writers' history (qos.depth, 1 s here) loses samples,
    # and a restart's start-up load is when that happens (a CI run lost 12.64-16.91 s).
    landed_after_s = t_last + stale_after_s + HOVER_HEIGHT_M / DESCENT_RATE_M_S + 0.2
    assert t_back > landed_after_s, (t_last, t_back)
    landed = [m for m in truth if landed_after_s <= rb_stamp_s(m) <= t_back]
    assert landed and landed[-1].pose.pose.position.z < 0.1, (len(landed), t_back)
    # The restarted controller re-joined and flew back to the hover; the bag has it all.
    assert abs(truth[-1].pose.pose.position.z - HOVER_HEIGHT_M) < 0.1
    assert len(lines_of(processes, 'attitude_controller', 'command stale')) == 1
    assert controller_stamps[-1] > t_back + 4.0


def test_leaving_the_geofence_ends_the_run_with_the_reason(ros_domain, tmp_path):
    # A fence at 1.5 m on the square's way up to 2 m.
    proc = subprocess.run(launch_command(tmp_path / 'run', '--duration', '10', '--set',
                                         'sim_node.safety.geofence_max_m=[30.0,30.0,1.5]'),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report['end_reason'].startswith('left the geofence: z = 1.5')
    assert 'safety.geofence_max_m' in report['end_reason']
    assert 'the run ended early' in proc.stderr and 'Traceback' not in proc.stderr
    assert 5.0 < report['sim_s'] < 10.0
    # The engine ends the same run at the same instant, for the same reason.
    engine = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'simulate', '--json',
                             '--duration', '10', '--set',
                             'sim_node.safety.geofence_max_m=[30.0,30.0,1.5]'],
                            capture_output=True, text=True, timeout=300)
    assert engine.returncode == 3, engine.stderr
    summary = json.loads(engine.stdout)
    assert summary['end_reason'] == report['end_reason']
    assert summary['ise'] == report['ise']


def test_killed_controller_in_lockstep_stops_the_run_naming_it_and_the_bag_is_intact(
        ros_domain, tmp_path):
    from pathlib import Path

    from rosbags.highlevel import AnyReader
    run = graph_run(tmp_path / 'run', '--trajectory', 'square')
    processes, summary_path = run.processes, run.summary_path
    probe = Probe()
    try:
        truth = probe.subscribe(Odometry, f'{NS}/ground_truth/odometry')
        assert probe.spin_until(lambda: truth and stamp_s(truth[-1]) >= 5.0, 120.0), \
            processes.lines[-20:]
    except BaseException:
        probe.close()
        processes.wait(timeout_s=60.0)
        raise
    t_kill = stamp_s(truth[-1])
    result, errors = kill_in_lockstep(processes, probe, 'position_controller')
    # The killed node alone: a live one named too was a stall of Fast DDS's shared memory
    # (config/fastdds.xml says why the nodes listen over UDP only).
    assert errors and errors[-1].rsplit(': ', 1)[-1] == 'position_controller', \
        processes.lines[-10:]
    assert not [line for line in processes.lines if 'Traceback' in line]
    # Quiet as it was, the run kept every node's log, and its error quotes the failed
    # node's last lines.
    assert errors[-1] in (tmp_path / 'run' / 'launch.log').read_text().splitlines()
    with pytest.raises(GraphRunError) as failure:
        run.summary(result)
    assert errors[-1] in str(failure.value) and 'launch.log' in str(failure.value)
    summary = json.loads(summary_path.read_text())
    # Lockstep time cannot pass the step whose command never came: the run covers the
    # flight up to the kill (t_kill is the probe's last sight, so at or before it).
    assert summary['duration_s'] >= t_kill - 0.01
    with AnyReader([Path(summary['bag'])]) as reader:
        counts = {}
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    assert counts[f'{NS}/ground_truth/odometry'] == summary['topics'][f'{NS}/ground_truth/odometry']['recorded']
    assert counts[f'{NS}/ground_truth/odometry'] >= int(t_kill * 100)
