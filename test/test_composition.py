"""Nodes in one process (``fmfc launch --compose``, ``fmfc_container``): which nodes share
a process, the container's command line, and over DDS the same numbers, nodes, topics,
parameters and clean stop as separate processes."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmfc_ros.graph.composition import (CONTAINER_EXECUTABLE, Container, compose,
                                        executables_of, parse_container_arguments)
from fmfc_ros.graph.file import NodeLaunch, load_graph
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.params.files import ParameterError
from fmfc_ros.runtime.stop import blocked_in_children
from test_cli_validation import run

HERE = Path(__file__).resolve().parent
NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder')


def fleet_nodes(count: int) -> list[NodeLaunch]:
    """One simulator and recorder, and each vehicle's three nodes under its namespace."""
    nodes = [NodeLaunch('fmfc_ros', 'sim_node', 'sim_node', 'fleet')]
    for k in range(count):
        nodes += [NodeLaunch('fmfc_ros', executable, executable, f'hummingbird_{k}')
                  for executable in ('trajectory_generator', 'position_controller',
                                     'attitude_controller')]
    return nodes + [NodeLaunch('fmfc_ros', 'metrics_recorder', 'metrics_recorder', 'fleet')]


# -- which nodes share a process ---------------------------------------------------------
def test_none_keeps_every_node_its_own_process():
    nodes = list(load_graph().nodes)
    assert compose(nodes, 'none') == nodes


def test_vehicle_puts_each_namespaces_vehicle_nodes_in_one_container():
    nodes = fleet_nodes(3)
    processes = compose(nodes, 'vehicle')
    assert [executables_of(p) for p in processes] == [
        ('sim_node',), *[('trajectory_generator', 'position_controller',
                          'attitude_controller')] * 3, ('metrics_recorder',)]
    containers = [p for p in processes if isinstance(p, Container)]
    assert [c.name for c in containers] == [f'hummingbird_{k}_vehicle_container' for k in range(3)]
    assert all({m.namespace for m in c.members} == {f'hummingbird_{k}'}
               for k, c in enumerate(containers))


def test_all_puts_every_node_in_one_container_and_the_graph_file_composes():
    nodes = list(load_graph().nodes)
    (container,) = compose(nodes, 'all')
    assert container.executables == NODES and container.executable == CONTAINER_EXECUTABLE
    vehicle = compose(nodes, 'vehicle')
    assert [executables_of(p) for p in vehicle] == [
        ('sim_node',), ('trajectory_generator', 'position_controller', 'attitude_controller'),
        ('metrics_recorder',)]


def test_a_container_runs_under_the_launch_prefix_most_of_its_members_have():
    loop, support = ('chrt', '--fifo', '20'), ('chrt', '--fifo', '10')
    members = (NodeLaunch('fmfc_ros', 'trajectory_generator', 't', 'v', launch_prefix=support),
               NodeLaunch('fmfc_ros', 'position_controller', 'p', 'v', launch_prefix=loop),
               NodeLaunch('fmfc_ros', 'attitude_controller', 'a', 'v', launch_prefix=loop))
    assert Container('c', members).launch_prefix == loop
    assert Container('c', members[:2]).launch_prefix == support   # a tie: the first member's


def test_bad_compose_values_are_refused():
    with pytest.raises(ParameterError, match="compose 'every'; accepted: none, vehicle, all"):
        compose([], 'every')


def test_fmfc_launch_refuses_a_bad_compose_value_in_one_line(tmp_path):
    code, err = run(['launch', '--compose', 'vehicles'], tmp_path)
    assert code == 2
    assert err.count('\n') == 1 and "--compose: invalid choice: 'vehicles'" in err, err


# -- the container's command line --------------------------------------------------------
def test_the_container_command_line_gives_each_member_its_own_arguments(tmp_path):
    graph = load_graph()
    (container,) = compose(graph.nodes, 'all')
    extra = {'position_controller': {'controller_type': 'ipd'}}
    argv = container.arguments(tmp_path, extra)
    parsed = parse_container_arguments(argv)
    assert [name for name, _ in parsed] == list(NODES)
    for (name, args), member in zip(parsed, container.members):
        inline = tmp_path / f'{member.name}.params.yaml'
        assert args == member.ros_arguments(inline)   # what its own process is given
    assert 'controller_type: ipd' in (tmp_path / 'position_controller.params.yaml').read_text()


@pytest.mark.parametrize('argv, message', [
    ([], 'no node to run'),
    (['--ros-args'], "expected a node executable, got '--ros-args'"),
    (['sim_node', 'position_controller'], "after 'sim_node': expected --ros-args or '--'"),
])
def test_a_malformed_container_command_line_is_one_line(argv, message):
    with pytest.raises(ValueError, match=message):
        parse_container_arguments(argv)


@pytest.mark.parametrize('argv, message', [
    (['bag_player', '--'], "unknown node executable 'bag_player'; accepted: sim_node"),
    (['sim_node', '--', 'sim_node', '--'],
     "one loop per container (the simulator's), got 2: sim_node, sim_node"),
])
def test_the_container_refuses_what_it_cannot_run_with_exit_2(argv, message):
    done = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'run', CONTAINER_EXECUTABLE,
                           *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith(f'[{CONTAINER_EXECUTABLE}] error: {message}'), line


# -- over DDS -----------------------------------------------------------------------------
def launch(out: Path, *args: str) -> subprocess.Popen:
    command = [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out), '--json',
               '--quiet', *args]
    with blocked_in_children():
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)


def started_processes(out: Path) -> list[str]:
    return [line.split()[2] for line in (out / 'launch.log').read_text().splitlines()
            if line.startswith('[launch] started ')]


@pytest.mark.dds
@pytest.mark.parametrize('compose_mode, processes', [
    ('vehicle', {'hummingbird_vehicle_container', 'sim_node', 'metrics_recorder'}),
    ('all', {'graph_container'})])
def test_a_composed_lockstep_square_gives_the_engines_numbers_bit_for_bit(
        ros_domain, tmp_path, compose_mode, processes):
    from fmfc_ros.engine.flight import simulate
    from graph_helpers import run_graph
    duration_s = 20.0
    report = run_graph(tmp_path / 'run', '--compose', compose_mode, '--duration', str(duration_s))
    engine = simulate(RunSpec(duration_s=duration_s)).summary().as_dict()
    assert report['samples'] == engine['samples'] == 2000
    assert (report['ise'], report['isci'], report['max_abs_error_m']) == (
        engine['ise'], engine['isci'], engine['max_abs_error_m'])
    assert report['dropped'] == {}
    assert set(started_processes(tmp_path / 'run')) == processes
    config = json.loads((tmp_path / 'run' / 'run_config.json').read_text())
    assert config['run']['compose'] == compose_mode


def watch_then_stop(out: Path, compose_mode: str) -> tuple[dict, Path]:
    """A long lockstep flight under ``compose_mode``, watched by a plain rclpy peer, then
    SIGINT in the middle of it; checks that it stopped cleanly with its files written."""
    from fmfc_ros.bag.reader import BagReader
    process = launch(out, '--compose', compose_mode, '--trajectory', 'soak', '--duration',
                     '600')
    try:
        watcher = subprocess.run([sys.executable, str(HERE / 'graph_watcher.py'), 'hummingbird',
                                  *NODES], capture_output=True, text=True, timeout=180)
        assert watcher.returncode == 0, watcher.stderr[-3000:]
        assert process.poll() is None, 'the flight ended before the stop'
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr[-3000:]
    assert 'Traceback' not in stdout + stderr + (out / 'launch.log').read_text()
    with BagReader(out / 'bag') as reader:
        assert '/hummingbird/command/motor_speed' in reader.topics()
    stats = json.loads((out / 'sim_stats.json').read_text())
    summary = json.loads((out / 'summary.json').read_text())
    assert stats['stopped_by'] == 'SIGINT' and 0 < stats['steps'] < 60_000
    assert summary['drain']['ended_by'] == 'quiet', summary['drain']
    received = {topic: counts['received'] for topic, counts in summary['topics'].items()}
    for topic, published in stats['published'].items():
        # Every message the simulator sent; the odometry's latched publisher sends its last
        # sample once more to every reader when the watcher matches (runtime.publishers).
        again = 1 if topic == '/hummingbird/odometry_sensor1/odometry' else 0
        assert published <= received.get(topic, 0) <= published + again, (topic, published,
                                                                          received)
    return json.loads(watcher.stdout.strip().splitlines()[-1]), out


def comparable(parameters: dict) -> dict:
    """Each node's parameters without the run's own output paths (another directory)."""
    return {node: {k: v for k, v in values.items() if not k.endswith('_path')}
            for node, values in parameters.items()}


@pytest.mark.dds
def test_composed_graphs_show_the_same_nodes_topics_and_parameters_and_stop_cleanly(
        ros_domain, tmp_path):
    """From a separate plain-rclpy process with default QoS: the same node names, topics
    with their types and parameters, whether each node has its own process, the vehicle's
    share one, or all share one; SIGINT in the middle of each flight stops it cleanly (the
    bag readable, the summary written, the recorder with every message sent)."""
    seen = {mode: watch_then_stop(tmp_path / mode, mode)[0] for mode in ('none', 'vehicle', 'all')}
    separate = seen['none']
    assert separate['nodes'] == sorted(f'/hummingbird/{name}' for name in NODES)
    assert '/hummingbird/command/motor_speed' in separate['topics']
    assert separate['parameters']['position_controller']['controller_type'] == 'fipd'
    for mode in ('vehicle', 'all'):
        assert seen[mode]['nodes'] == separate['nodes'], mode
        assert seen[mode]['topics'] == separate['topics'], mode
        assert comparable(seen[mode]['parameters']) == comparable(separate['parameters']), mode
        assert all(seen[mode]['received'].values()), mode
    assert set(started_processes(tmp_path / 'all')) == {'graph_container'}


@pytest.mark.dds
def test_a_container_of_every_node_stops_cleanly_at_any_moment(ros_domain, tmp_path):
    """SIGINT or SIGTERM while the container starts (its nodes half built), waits for its
    peers or flies: exit 0, no traceback, and a bag begun is readable."""
    from fmfc_ros.bag.reader import BagReader
    for k, (delay_s, sig) in enumerate(((0.05, signal.SIGINT), (0.6, signal.SIGTERM),
                                        (2.5, signal.SIGINT), (6.0, signal.SIGTERM))):
        bag = tmp_path / f'bag{k}'
        argv = []
        for name in NODES:
            extra = ['-p', f'bag_path:={bag}'] if name == 'metrics_recorder' else []
            extra += ['-p', 'duration_s:=600.0'] if name == 'sim_node' else []
            argv += [name, '--ros-args', '-r', '__ns:=/hummingbird', *extra, '--']
        with blocked_in_children():
            process = subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run',
                                        CONTAINER_EXECUTABLE, *argv], stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True)
        time.sleep(delay_s)
        process.send_signal(sig)
        try:
            out, err = process.communicate(timeout=60)
        finally:
            if process.poll() is None:
                process.kill()
        assert process.returncode == 0, (delay_s, err[-3000:])
        assert 'Traceback' not in out + err, (delay_s, (out + err)[-3000:])
        if bag.exists():
            with BagReader(bag) as reader:
                reader.topics()


@pytest.mark.dds
def test_a_member_that_refuses_its_configuration_ends_the_container_with_exit_2(
        ros_domain, tmp_path):
    """A node built after the recorder refuses its parameters: one line naming it, exit 2,
    and the recorder's bag, already begun, is closed readable."""
    from fmfc_ros.bag.reader import BagReader
    bag = tmp_path / 'bag'
    done = subprocess.run(
        [sys.executable, '-m', 'fmfc_ros.cli', 'run', CONTAINER_EXECUTABLE,
         'metrics_recorder', '--ros-args', '-r', '__ns:=/hummingbird', '-p', f'bag_path:={bag}',
         '--', 'position_controller', '--ros-args', '-r', '__ns:=/hummingbird', '-p',
         'controller_type:=bogus', '--'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr[-3000:]
    errors = [line for line in done.stderr.splitlines() if 'error:' in line]
    assert len(errors) == 1 and "controller_type" in errors[0] and 'bogus' in errors[0], errors
    assert 'Traceback' not in done.stdout + done.stderr
    with BagReader(bag) as reader:
        reader.topics()
