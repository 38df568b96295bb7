"""Fleets in one world (docs/fleet.md): the fleet file's rules, every vehicle of the
engine's fleet flying as it would alone, the separation monitor, and the node graph's
fleet (one simulator, each vehicle's nodes under its namespace, one bag) equal to the
engine bit for bit per vehicle."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from fmfc_ros.engine.fleet import FleetEngine
from fmfc_ros.engine.flight import Engine
from fmfc_ros.graph.fleet import check_fleet, load_fleet, shorthand_fleet
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.params.files import ParameterError

from graph_helpers import run_graph

REPO = Path(__file__).resolve().parents[1]


def fleet_file(tmp_path: Path, vehicles: list) -> Path:
    path = tmp_path / 'fleet.yaml'
    path.write_text(yaml.safe_dump({'fleet': {'vehicles': vehicles}}))
    return path


MIXED = [
    {'name': 'hummingbird_0', 'airframe': 'hummingbird', 'controller': 'fipd',
     'trajectory': 'square', 'offset_m': [0.0, 0.0, 0.0]},
    {'name': 'pelican_1', 'airframe': 'pelican', 'controller': 'ipd', 'trajectory': 'circle',
     'offset_m': [6.0, 0.0, 0.0], 'set': {'position_controller': {'ipd.kp': [0.7, 0.7, 8.0]}}},
    {'name': 'firefly_2', 'airframe': 'firefly', 'controller': 'lee', 'trajectory': 'helix',
     'offset_m': [0.0, 6.0, 0.0]},
]


# -- the fleet file's rules ----------------------------------------------------------------
BAD_FLEETS = [
    ([{'name': 'a', 'offset_m': [0, 0, 0]}, {'name': 'a', 'offset_m': [3, 0, 0]}],
     "vehicles[1] ('a'): duplicate name (also vehicles[0])"),
    ([{'name': 'a', 'airframe': 'blimp'}], "vehicles[0] ('a'): airframe: parameter 'vehicle_name' = 'blimp'"),
    ([{'name': 'a', 'controller': 'mpc'}], "vehicles[0] ('a'): unknown controller 'mpc'; accepted: fipd"),
    ([{'name': 'a', 'trajectory': 'zigzag'}], "vehicles[0] ('a'): unknown trajectory 'zigzag'"),
    ([{'name': 'a'}, {'name': 'b', 'offset_m': [0.3, 0.0, 0.0]}],
     "vehicles[1] ('b'): starts 0.300 m from vehicles[0] ('a'): start positions must be at least "
     'safety.min_separation_m = 0.68 m apart'),
    ([{'name': '0drone'}], "vehicles[0] ('0drone'): name '0drone' is not a valid ROS namespace"),
    ([{'name': 'a/b'}], "vehicles[0] ('a/b'): name 'a/b' is not a valid ROS namespace"),
    ([{'name': 'a__b'}], "vehicles[0] ('a__b'): name 'a__b' is not a valid ROS namespace"),
    ([{'name': 'a', 'colour': 'red'}], "vehicles[0] ('a'): unknown key(s) colour"),
    ([{'name': 'a', 'offset_m': [0, 0]}], "vehicles[0] ('a'): offset_m [0, 0] must be 3 finite"),
    ([{'name': 'a', 'set': {'sim_node': {'physics_rate_hz': 500.0}}}],
     "vehicles[0] ('a'): set sim_node physics_rate_hz: the world's, not a vehicle's"),
    ([{'name': 'a', 'set': {'position_controller': {'fipd.kp_zz': 1.0}}}],
     "vehicles[0] ('a'): override position_controller.fipd.kp_zz: position_controller has no "
     "parameter 'fipd.kp_zz'"),
]


@pytest.mark.parametrize('vehicles, message', BAD_FLEETS)
def test_a_bad_fleet_file_is_refused_naming_the_entry_and_the_rule(tmp_path, vehicles, message):
    with pytest.raises(ParameterError) as refused:
        check_fleet(load_fleet(fleet_file(tmp_path, vehicles)), RunSpec())
    assert message in str(refused.value)


@pytest.mark.parametrize('command', ['simulate', 'launch'])
def test_the_commands_refuse_a_bad_fleet_in_one_line_before_anything_starts(tmp_path, command):
    path = fleet_file(tmp_path, BAD_FLEETS[0][0])
    out = tmp_path / 'run'
    extra = ['--out', str(out)] if command == 'launch' else []
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', command, '--fleet', str(path),
                           *extra], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'duplicate name' in lines[0] and str(path) in lines[0]
    assert not out.exists()   # no output directory, no process


def test_the_shorthand_names_the_vehicles_after_the_airframe_on_a_grid():
    fleet = shorthand_fleet(5, 'pelican')
    assert fleet.names == tuple(f'pelican_{i}' for i in range(5))
    spacing = yaml.safe_load((REPO / 'config' / 'fleet.yaml').read_text())[
        '/**']['ros__parameters']['fleet']['spacing_m']
    assert [v.offset_m for v in fleet.vehicles] == [
        (0.0, 0.0, 0.0), (spacing, 0.0, 0.0), (2 * spacing, 0.0, 0.0),
        (0.0, spacing, 0.0), (spacing, spacing, 0.0)]
    with pytest.raises(ParameterError, match=r'--vehicles.*\[1, 100\]'):
        shorthand_fleet(0, None)


# -- the engine's fleet -------------------------------------------------------------------
def test_every_vehicle_of_a_mixed_fleet_flies_as_it_would_alone(tmp_path):
    """Airframes, controllers, trajectories, gains and offsets of their own: each vehicle's
    figures and final state are those of the engine flying its run alone."""
    fleet = load_fleet(fleet_file(tmp_path, MIXED))
    base = RunSpec(duration_s=12.0)
    together = FleetEngine(fleet, base)
    result = together.run()
    assert result.end_reason is None
    specs = check_fleet(fleet, base)
    for name, spec, engine, flown in zip(fleet.names, specs, together.engines, result.results):
        alone = Engine(spec)
        single = alone.run()
        assert (flown.metrics.ise, flown.metrics.isci) == (single.metrics.ise, single.metrics.isci), name
        assert engine.plant.truth() == alone.plant.truth(), name
        assert flown.names == single.names
    assert [r.names['vehicle'] for r in result.results] == ['hummingbird', 'pelican', 'firefly']
    assert [r.names['controller'] for r in result.results] == ['fipd', 'ipd', 'lee']
    # The offset moves the start and the trajectory alike.
    start = [e.plant.truth().position_m for e in FleetEngine(fleet, base).engines]
    assert start[1][0] - start[0][0] == 6.0 and start[2][1] - start[0][1] == 6.0
    assert together.engines[1].trajectory.sample(0).position_m[0] == 6.0 + Engine(
        RunSpec(trajectory='circle')).trajectory.sample(0).position_m[0]
    # The vehicle's own gains are its alone.
    assert together.engines[1]._position_params['ipd.kp'] == [0.7, 0.7, 8.0]
    assert Engine(RunSpec(controller='ipd'))._position_params['ipd.kp'] != [0.7, 0.7, 8.0]


def test_two_vehicles_closer_than_the_minimum_end_the_run_naming_the_pair(tmp_path):
    """The square passes 1 m above the hovering vehicle: with 1.2 m required, the run ends
    there, naming both and the distance."""
    fleet = load_fleet(fleet_file(tmp_path, [
        {'name': 'a', 'trajectory': 'square'},
        {'name': 'b', 'trajectory': 'hover', 'offset_m': [2.0, 0.0, 0.0]}]))
    base = RunSpec(controller='fipd', overrides={'sim_node': {'safety.min_separation_m': 1.2}})
    result = FleetEngine(fleet, base).run()
    assert result.end_reason is not None
    assert result.end_reason.startswith('vehicles a and b ')
    assert 'closer than safety.min_separation_m = 1.2 m' in result.end_reason
    distance = float(result.end_reason.split()[4])
    assert 1.1 < distance < 1.2
    assert 10.0 < result.sim_s < 15.0   # on the square's second leg
    assert all(r.sim_s == result.sim_s for r in result.results)


def test_simulate_prints_one_row_per_vehicle(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'simulate', '--vehicles', '3',
                           '--duration', '3', '--json'], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert list(report['vehicles']) == ['hummingbird_0', 'hummingbird_1', 'hummingbird_2']
    alone = Engine(RunSpec(duration_s=3.0)).run()
    assert report['vehicles']['hummingbird_0']['ise'] == alone.metrics.ise


# -- the graph's fleet --------------------------------------------------------------------
def _engine_fleet(fleet, base):
    result = FleetEngine(fleet, base).run()
    return {n: (r.metrics.ise, r.metrics.isci, r.metrics.samples)
            for n, r in zip(result.names, result.results)}


def _bag_metrics(bag: str) -> dict:
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'metrics', bag, '--json'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)['vehicles']


def test_launch_vehicles_4_flies_four_vehicles_in_lockstep_equal_to_the_engine(ros_domain, tmp_path):
    """One simulator, four vehicles under /hummingbird_0 .. /hummingbird_3, one bag: each
    vehicle's ISE and ISCI over the graph, online and from the bag, are the engine's."""
    report = run_graph(tmp_path / 'run', '--vehicles', '4', '--duration', '8')
    engine = _engine_fleet(shorthand_fleet(4, None), RunSpec(duration_s=8.0))
    assert list(report['vehicles']) == list(engine)
    for name, (ise, isci, samples) in engine.items():
        flown = report['vehicles'][name]
        assert (flown['ise'], flown['isci'], flown['samples']) == (ise, isci, samples), name
    assert report['end_reason'] is None
    bag = report['bag']
    offline = _bag_metrics(bag)
    for name, (ise, isci, samples) in engine.items():
        assert (offline[name]['ise'], offline[name]['isci']) == (ise, isci), name
    from fmfc_ros.bag.reader import BagReader
    with BagReader(bag) as reader:
        topics = reader.topics()
    for name in engine:
        for topic in ('odometry_sensor1/odometry', 'ground_truth/odometry', 'command/motor_speed',
                      'command/trajectory', 'command/attitude_thrust'):
            assert f'/{name}/{topic}' in topics
    assert '/clock' in topics
    stats = json.loads((tmp_path / 'run' / 'sim_stats.json').read_text())
    assert stats['commands_refused'] == 0 and stats['steps'] == 800


def test_a_mixed_fleet_over_the_graph_equals_the_engine(ros_domain, tmp_path):
    path = fleet_file(tmp_path, MIXED)
    report = run_graph(tmp_path / 'run', '--fleet', str(path), '--duration', '6')
    engine = _engine_fleet(load_fleet(path), RunSpec(duration_s=6.0))
    for name, (ise, isci, samples) in engine.items():
        flown = report['vehicles'][name]
        assert (flown['ise'], flown['isci'], flown['samples']) == (ise, isci, samples), name
    assert [report['vehicles'][n]['vehicle'] for n in engine] == ['hummingbird', 'pelican', 'firefly']
    assert [report['vehicles'][n]['attitude_controller'] for n in engine] == ['pid', 'pid', 'lee']


CLOCK_PUBLISHER = textwrap.dedent('''
    import rclpy
    from rosgraph_msgs.msg import Clock
    rclpy.init()
    node = rclpy.create_node('other_simulator')
    publisher = node.create_publisher(Clock, '/clock', 10)
    print('up', flush=True)
    while rclpy.ok():
        publisher.publish(Clock())
        rclpy.spin_once(node, timeout_sec=0.1)
''')


def test_a_second_clock_on_the_domain_is_refused_naming_its_node(ros_domain, tmp_path):
    """Another simulator (here a plain rclpy node with default QoS) already publishes
    /clock on the domain: the graph's simulator refuses to start, naming it."""
    other = subprocess.Popen([sys.executable, '-c', CLOCK_PUBLISHER], stdout=subprocess.PIPE,
                             text=True, env={**os.environ})
    try:
        assert other.stdout.readline().strip() == 'up'
        proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--vehicles', '2',
                               '--duration', '2', '--quiet', '--out', str(tmp_path / 'run')],
                              capture_output=True, text=True, timeout=300)
    finally:
        other.terminate()
        other.wait(timeout=30)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'another node publishes /clock on this domain: /other_simulator' in proc.stderr


# -- a vehicle whose controller dies ------------------------------------------------------
def test_real_time_a_vehicle_whose_controller_dies_descends_and_the_rest_fly_on(ros_domain, tmp_path):
    """SIGKILL one vehicle's position controller mid-flight: its attitude controller's
    failsafe lands it; the other vehicle holds its hover; the simulator and the recorder
    fly to the end."""
    from rosgraph_msgs.msg import Clock
    from test_failsafe_graph import (HOVER_HEIGHT_M, HOVER_ONLY, bag_messages, rb_named,
                                     rb_stamp_s, start_graph, wait_for_clock)
    from graph_helpers import Probe
    processes, summary_path = start_graph(tmp_path / 'run', '--vehicles', '2', '--mode',
                                          'realtime', '--trajectory', 'soak', '--duration', '16',
                                          *HOVER_ONLY)
    probe = Probe()
    try:
        clock = probe.subscribe(Clock, '/clock', depth=10)
        assert wait_for_clock(probe, clock, 7.0, 120.0), processes.lines[-20:]
        victim = processes.nodes['hummingbird_1/position_controller']
        os.killpg(victim.process.pid, signal.SIGKILL)
    finally:
        probe.close()
    result = processes.wait(timeout_s=120.0)
    assert 'sim_node' not in result.failed and 'metrics_recorder' not in result.failed, \
        result.lines[-30:]
    stats = json.loads((tmp_path / 'run' / 'sim_stats.json').read_text())
    assert stats['sim_s'] == pytest.approx(16.0) and stats['end_reason'] is None
    topics = [f'/hummingbird_{i}/{t}' for i in (0, 1)
              for t in ('ground_truth/odometry', 'attitude_controller/state')]
    bag = bag_messages(summary_path, topics)
    kept, lost = (bag[f'/hummingbird_{i}/ground_truth/odometry'] for i in (0, 1))
    assert abs(kept[-1].pose.pose.position.z - HOVER_HEIGHT_M) < 0.1
    assert lost[-1].pose.pose.position.z < 0.1, 'the vehicle without its controller did not land'
    assert not [s for s in bag['/hummingbird_0/attitude_controller/state'] if rb_named(s, 'failsafe')]
    assert [s for s in bag['/hummingbird_1/attitude_controller/state']
            if rb_named(s, 'failsafe') and rb_stamp_s(s) > 7.0]


def test_lockstep_a_vehicle_whose_controller_dies_stops_the_run_naming_it(ros_domain, tmp_path):
    from rosgraph_msgs.msg import Clock
    from test_failsafe_graph import graph_run, kill_in_lockstep, wait_for_clock
    from graph_helpers import Probe
    run = graph_run(tmp_path / 'run', '--vehicles', '2', '--trajectory', 'square')
    processes = run.processes
    probe = Probe()
    try:
        clock = probe.subscribe(Clock, '/clock', depth=10)
        assert wait_for_clock(probe, clock, 3.0, 120.0), processes.lines[-20:]
    except BaseException:
        probe.close()
        processes.wait(timeout_s=60.0)
        raise
    _, errors = kill_in_lockstep(processes, probe, 'hummingbird_1/position_controller')
    assert errors and errors[-1].rsplit(': ', 1)[-1] == '/hummingbird_1/position_controller', \
        processes.lines[-10:]


# -- Foxglove ------------------------------------------------------------------------------
def test_foxglove_draws_every_vehicle_of_the_fleet_with_its_reference(ros_domain, tmp_path):
    """One bridge for the world: the 3D view holds each vehicle (ids under its name), its
    reference and its path ahead, where the vehicle is; its parameters are served per
    vehicle; the figures are the engine's."""
    from foxglove_client import decode, double, message_fields
    from test_foxglove import SCENE, Launch
    launch = Launch(tmp_path / 'run', '--vehicles', '2', '--duration', '12')
    client = launch.client()
    try:
        client.wait_channel('/hummingbird_1/odometry_sensor1/odometry')
        scene = client.subscribe(SCENE)

        def both_drawn() -> bool:
            if not client.messages[scene]:
                return False
            update = decode(client.messages[scene][-1].payload, 'foxglove.SceneUpdate',
                            message_fields(client.channel(SCENE)['schema']))
            ids = {e['id'][0].decode() for e in update.get('entities', [])}
            return {'hummingbird_0/vehicle', 'hummingbird_1/vehicle',
                    'hummingbird_1/path_ahead'} <= ids
        assert client.pump(both_drawn, 240.0)
        update = decode(client.messages[scene][-1].payload, 'foxglove.SceneUpdate',
                        message_fields(client.channel(SCENE)['schema']))
    finally:
        client.close()
    report = launch.finish()
    entities = {e['id'][0].decode(): e for e in update['entities']}

    def x_of(point) -> float:   # protobuf leaves a field at 0 out
        return double(point['x'][0]) if 'x' in point else 0.0
    x = {name: x_of(entities[f'{name}/vehicle']['cubes'][0]['pose'][0]['position'][0])
         for name in ('hummingbird_0', 'hummingbird_1')}
    spacing = shorthand_fleet(2, None).vehicles[1].offset_m[0]
    assert x['hummingbird_1'] - x['hummingbird_0'] == pytest.approx(spacing, abs=0.05)
    ahead = entities['hummingbird_1/path_ahead']['lines'][0]['points']
    assert all(x_of(p) >= spacing - 0.05 for p in ahead)   # its own path, moved
    engine = _engine_fleet(shorthand_fleet(2, None), RunSpec(duration_s=12.0))
    assert {n: (v['ise'], v['isci'], v['samples']) for n, v in report['vehicles'].items()} == engine


@pytest.mark.parametrize('compose', ['vehicle', 'all'])
def test_a_composed_fleet_flies_the_engines_numbers(ros_domain, tmp_path, compose):
    """`--compose vehicle`: one process per vehicle; `all`: the whole world in one."""
    report = run_graph(tmp_path / 'run', '--vehicles', '3', '--duration', '4',
                       '--compose', compose)
    engine = _engine_fleet(shorthand_fleet(3, None), RunSpec(duration_s=4.0))
    assert {n: (v['ise'], v['isci'], v['samples']) for n, v in report['vehicles'].items()} == engine
    log = (tmp_path / 'run' / 'launch.log').read_text()
    started = [line for line in log.splitlines() if line.startswith('[launch] started')]
    assert len(started) == (5 if compose == 'vehicle' else 1), started


def test_one_vehicles_nodes_started_apart_fly_the_engines_numbers(ros_domain, tmp_path):
    """`--nodes` with a fleet: a vehicle's three nodes as another host would start them
    (`<vehicle>/<node>`, a second `fmfc launch` on the same domain, here on this host),
    the world and the other vehicle in the first; lockstep per vehicle as the engine."""
    from graph_helpers import launch_command
    theirs = ','.join(f'hummingbird_1/{n}' for n in
                      ('trajectory_generator', 'position_controller', 'attitude_controller'))
    ours = ','.join(['sim_node', 'metrics_recorder'] + [f'hummingbird_0/{n}' for n in
                     ('trajectory_generator', 'position_controller', 'attitude_controller')])
    common = ('--vehicles', '2', '--duration', '4')
    world = subprocess.Popen(launch_command(tmp_path / 'a', *common, '--nodes', ours),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    other = subprocess.Popen([c for c in launch_command(tmp_path / 'b', *common, '--nodes', theirs)
                              if c != '--json'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = world.communicate(timeout=300)
    finally:
        other.send_signal(signal.SIGINT)
        other.communicate(timeout=120)
    assert world.returncode == 0, stderr
    report = json.loads(stdout.strip().splitlines()[-1])
    engine = _engine_fleet(shorthand_fleet(2, None), RunSpec(duration_s=4.0))
    assert {n: (v['ise'], v['isci'], v['samples']) for n, v in report['vehicles'].items()} == engine
    assert other.returncode == 0
    started = (tmp_path / 'b' / 'launch.log').read_text()
    assert 'started hummingbird_1/position_controller' in started and 'sim_node' not in started
