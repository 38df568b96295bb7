"""Real-time scheduling of the control loop: ``launch-prefix`` in the graph file and
``fmfc launch --rt-priority`` (chrt --fifo where the OS permits it)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fmfc_ros.runtime import graph_run, launcher
from fmfc_ros.graph.file import load_graph
from fmfc_ros.runtime.launcher import GraphProcesses, fifo_priority_problem
from fmfc_ros.params.files import ParameterError

LOOP_NODES = {'sim_node', 'position_controller', 'attitude_controller'}


def test_launch_prefix_is_substituted_split_and_put_before_the_executable(tmp_path):
    graph_file = tmp_path / 'graph.yaml'
    graph_file.write_text(
        "launch:\n- arg: {name: prefix, default: ''}\n"
        "- node: {pkg: fmfc_ros, exec: sim_node, name: sim_node, 'launch-prefix': $(var prefix)}\n")
    assert load_graph(graph_file).nodes[0].launch_prefix == ()
    graph = load_graph(graph_file, {'prefix': "nice -n '5'"})
    node = graph.nodes[0]
    assert node.launch_prefix == ('nice', '-n', '5')
    command = GraphProcesses(graph, tmp_path / 'params', output=None).command(node)
    assert command[:3] == ['nice', '-n', '5'] and command[3].endswith('sim_node')
    assert command[4] == '--ros-args'


def test_a_malformed_launch_prefix_is_refused_naming_it(tmp_path):
    graph_file = tmp_path / 'graph.yaml'
    graph_file.write_text("launch:\n- node: {pkg: fmfc_ros, exec: sim_node, name: sim_node, "
                          "'launch-prefix': 'chrt \"--fifo'}\n")
    with pytest.raises(ParameterError, match='launch-prefix'):
        load_graph(graph_file)


def test_the_graph_puts_the_loop_and_the_other_nodes_under_their_prefixes():
    assert all(n.launch_prefix == () for n in load_graph().nodes)
    graph = load_graph(None, {'loop_prefix': 'chrt --fifo 20', 'support_prefix': 'chrt --fifo 10'})
    prefixes = {n.name: n.launch_prefix for n in graph.nodes}
    assert {n for n, p in prefixes.items() if p == ('chrt', '--fifo', '20')} == LOOP_NODES
    assert {n for n, p in prefixes.items() if p == ('chrt', '--fifo', '10')} == \
        {'trajectory_generator', 'metrics_recorder'}


def test_realtime_runs_the_loop_under_sched_fifo_where_permitted(monkeypatch):
    asked, warned = [], []
    monkeypatch.setattr(graph_run, 'fifo_priority_problem', lambda p: asked.append(p))
    assert graph_run.scheduling_prefixes('realtime', 30, warned.append) == {
        'loop_prefix': 'chrt --fifo 30', 'support_prefix': 'chrt --fifo 20'}
    assert graph_run.scheduling_prefixes('realtime', 5, warned.append)['support_prefix'] == \
        'chrt --fifo 1'
    none = {'loop_prefix': '', 'support_prefix': ''}
    assert graph_run.scheduling_prefixes('lockstep', 20, warned.append) == none
    assert graph_run.scheduling_prefixes('realtime', 0, warned.append) == none
    assert asked == [30, 5] and warned == []


def test_realtime_without_permission_says_why_and_runs_at_normal_priority(monkeypatch):
    monkeypatch.setattr(graph_run, 'fifo_priority_problem',
                        lambda p: 'chrt: failed to set pid 0\'s policy: Operation not permitted')
    warned = []
    assert graph_run.scheduling_prefixes('realtime', 20, warned.append) == {
        'loop_prefix': '', 'support_prefix': ''}
    assert len(warned) == 1
    assert 'normal priority' in warned[0] and 'Operation not permitted' in warned[0]
    assert '--rt-priority 0' in warned[0]


def test_the_priority_check_names_a_missing_chrt(monkeypatch):
    monkeypatch.setattr(launcher.shutil, 'which', lambda name: None)
    assert fifo_priority_problem(20) == 'chrt (util-linux) is not installed'


def _fake_chrt(tmp_path, monkeypatch, script: str) -> Path:
    """A chrt on PATH that records its arguments and behaves as ``script`` says."""
    chrt = tmp_path / 'chrt'
    chrt.write_text(f'#!/bin/sh\necho "$@" >> {tmp_path}/calls\n{script}\n')
    chrt.chmod(0o755)
    monkeypatch.setenv('PATH', f'{tmp_path}{os.pathsep}{os.environ["PATH"]}')
    return tmp_path / 'calls'


def test_the_priority_check_tries_chrt_and_reports_its_refusal(tmp_path, monkeypatch):
    calls = _fake_chrt(tmp_path, monkeypatch,
                       "echo \"chrt: failed to set pid 0's policy: Operation not permitted\" >&2\n"
                       'exit 1')
    assert fifo_priority_problem(20) == "chrt: failed to set pid 0's policy: Operation not permitted"
    assert calls.read_text().split() == ['--fifo', '20', 'true']


def test_the_priority_check_passes_when_chrt_runs_the_command(tmp_path, monkeypatch):
    calls = _fake_chrt(tmp_path, monkeypatch, 'shift 2; exec "$@"')
    assert fifo_priority_problem(7) is None
    assert calls.read_text().split() == ['--fifo', '7', 'true']


def test_a_silent_chrt_failure_reports_its_exit_code(tmp_path, monkeypatch):
    _fake_chrt(tmp_path, monkeypatch, 'exit 4')
    assert fifo_priority_problem(20) == 'exit code 4'


@pytest.mark.parametrize('priority', ['100', '-1'])
def test_an_out_of_range_priority_is_refused(tmp_path, priority):
    result = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--mode', 'realtime',
                             '--rt-priority', priority, '--out', str(tmp_path / 'run')],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert (f'argument --rt-priority: {priority} is out of range; accepted: an integer in '
            '[0, 99]') in result.stderr, result.stderr
    assert not (tmp_path / 'run' / 'bag').exists()


@pytest.mark.parametrize('domain_id', ['233', '-1'])
def test_an_out_of_range_domain_id_is_refused(tmp_path, domain_id):
    # Fast DDS takes 233 and fails inside every node with "Calculated port number is too high".
    result = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--domain-id',
                             domain_id, '--out', str(tmp_path / 'run')],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert (f'argument --domain-id: {domain_id} is out of range; accepted: an integer in '
            '[0, 232]') in result.stderr, result.stderr
    assert not (tmp_path / 'run').exists()


def test_the_foxglove_bridge_runs_below_the_loop_and_outside_lockstep(tmp_path):
    from fmfc_ros.graph.run_spec import RunSpec
    graph = load_graph(None, {'loop_prefix': 'chrt --fifo 20', 'support_prefix': 'chrt --fifo 10',
                              'foxglove': 'true'})
    assert graph.node('foxglove_bridge').launch_prefix == ('chrt', '--fifo', '10')
    assert 'foxglove_bridge' not in {n.name for n in load_graph().nodes}   # only when asked
    run = graph_run.GraphRun(RunSpec(), tmp_path / 'run',
                             graph_run.GraphOptions(foxglove=('0.0.0.0', 9001)))
    assert 'foxglove_bridge' not in run.extra['sim_node']['lockstep.participants']
    assert {'trajectory_generator', 'metrics_recorder'} <= set(
        run.extra['sim_node']['lockstep.participants'])
    assert run.parameters['foxglove_bridge']['host'] == '0.0.0.0'
    assert run.parameters['foxglove_bridge']['port'] == 9001
    # Off loopback it is read-only unless asked (docs/security.md): fmfc launch
    # --foxglove-control sets client_control to allow.
    assert run.parameters['foxglove_bridge']['client_control'] == 'auto'
    steered = graph_run.GraphRun(RunSpec(), tmp_path / 'steered', graph_run.GraphOptions(
        foxglove=('0.0.0.0', 9001), foxglove_control=True))
    assert steered.parameters['foxglove_bridge']['client_control'] == 'allow'


def test_foxglove_control_needs_a_bridge(capsys, tmp_path):
    from fmfc_ros.cli import main
    assert main(['launch', '--foxglove-control', '--out', str(tmp_path / 'run')]) == 2
    assert not (tmp_path / 'run').exists()
    assert '--foxglove-control needs --foxglove' in capsys.readouterr().err


def test_foxglove_addresses_on_the_command_line(capsys, tmp_path):
    from fmfc_ros.cli import main
    assert main(['launch', '--foxglove', 'localhost:99999', '--out', str(tmp_path / 'run')]) == 2
    assert not (tmp_path / 'run').exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'fmfc launch: error: --foxglove' in err[0] and '0..65535' in err[0]
