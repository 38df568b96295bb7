"""Bad configuration is refused at start-up with one line naming the node, the parameter
and the accepted range (exit code 2), and bad command lines with a clear message and a
non-zero exit code; never a traceback."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.dds


def run_node(name, *ros_args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'run', name, '--ros-args',
                           '-r', '__ns:=/hummingbird', *ros_args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('name, args, fragments', [
    ('position_controller', ['-p', 'controller_type:=pid'],
     ['[position_controller]', "'pid'", 'fipd, ipd, fuzzy_pid']),
    ('position_controller', ['-p', 'limits.max_tilt_rad:=5.0'],
     ['limits.max_tilt_rad', '1.2']),
    ('position_controller', ['-p', 'limits.max_tilt_rad:=steep'],
     ['limits.max_tilt_rad', "'steep'"]),
    ('position_controller', ['-p', 'failsafe.stale_after_s:=0.0'],
     ['failsafe.stale_after_s', '(0, 60]']),
    ('attitude_controller', ['-p', 'attitude.kp:=[1.0, 2.0]'], ['attitude.kp', '3']),
    ('trajectory_generator', ['-p', 'trajectory:=zigzag'], ["'zigzag'", 'square']),
    ('sim_node', ['-p', 'scenario:=storm'], ["'storm'", 'nominal']),
    ('sim_node', ['-p', 'safety.geofence_min_m:=[0.0, 0.0, 5.0]', '-p',
                  'safety.geofence_max_m:=[1.0, 1.0, 1.0]'], ['safety.geofence_min_m', 'below']),
    ('metrics_recorder', ['-p', 'record_include:=["(unclosed"]'], ['record_include', 'regular']),
])
def test_bad_parameters_are_refused_at_start_naming_node_parameter_and_range(
        ros_domain, name, args, fragments):
    result = run_node(name, *args)
    assert result.returncode == 2, result.stderr[-2000:]
    line = [ln for ln in result.stderr.splitlines() if ln.startswith(f'[{name}] error:')]
    assert len(line) == 1, result.stderr[-2000:]
    for fragment in fragments:
        assert fragment in line[0], line[0]
    assert 'Traceback' not in result.stderr


@pytest.mark.parametrize('text, fragment', [
    ('', 'the parameter file is empty'),
    ('position_controller: {ros__parameters: [unclosed', 'malformed YAML'),
    ('just a string\n', 'expected a mapping of node names to ros__parameters'),
    ('position_controller:\n  ros__parameters: 3\n', 'is not a mapping'),
])
def test_empty_or_malformed_params_files_are_refused_at_start(ros_domain, tmp_path, text, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    result = run_node('position_controller', '--params-file', str(path))
    assert result.returncode == 2, result.stderr[-2000:]
    assert fragment in result.stderr and str(path) in result.stderr
    assert 'Traceback' not in result.stderr


def test_a_missing_params_file_is_refused_naming_it(ros_domain, tmp_path):
    missing = tmp_path / 'missing.yaml'
    result = run_node('attitude_controller', '--params-file', str(missing))
    assert result.returncode == 2
    assert str(missing) in result.stderr and 'Traceback' not in result.stderr


def fmfc(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize('args, code, message', [
    (('launch', '--bogus'), 2, 'unrecognized arguments: --bogus'),
    (('launch', '--graph', '/nonexistent/graph.yaml'), 2, 'graph file /nonexistent/graph.yaml not found'),
    (('launch', '--mode', 'turbo'), 2, "invalid choice: 'turbo'"),
    (('run', 'no_such_node'), 2, "unknown node 'no_such_node'"),
    (('bag', 'info', '/nonexistent/bag'), 2, '/nonexistent/bag'),
    (('frobnicate',), 2, "invalid choice: 'frobnicate'"),
])
def test_bad_command_lines_give_a_clear_message_and_a_non_zero_code(args, code, message):
    result = fmfc(*args)
    assert result.returncode == code, result.stderr
    assert message in result.stderr
    assert 'Traceback' not in result.stderr


def test_launch_refuses_an_existing_output_directory_unless_forced(tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    result = fmfc('launch', '--out', str(out))
    assert result.returncode == 2
    assert f'output directory {out} exists; pass --force' in result.stderr


def test_launch_refuses_an_unreadable_graph_file(tmp_path):
    graph = tmp_path / 'graph.yaml'
    graph.write_text('launch: [')
    result = fmfc('launch', '--graph', str(graph), '--out', str(tmp_path / 'run'))
    assert result.returncode == 2
    assert 'malformed YAML' in result.stderr and 'Traceback' not in result.stderr
