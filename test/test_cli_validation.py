"""Bad input on the command line (issue 31): a typo never changes a result silently, and no
value ends in a traceback. Each refusal is one line on stderr and exit code 2, before any
run, process or output file; test_cli_fuzz.py drives every option with generated values,
this module the cases the issue and its review named, by their messages."""
import contextlib
import io
import json
import os

import pytest

from fmfc_ros.cli import main
from fmfc_ros.cli.bag import run_labels
from fmfc_ros.cli.options import DRY_RUN_ENV
from fmfc_ros.engine.batch import run_specs
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.params.files import ParameterError


def run(argv, cwd):
    """``fmfc argv`` in this process, in ``cwd``: (exit code, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:   # argparse: --help (0) or an error (2)
                code = exc.code
    finally:
        os.chdir(here)
    return code, err.getvalue()


def refused(tmp_path, *argv):
    code, err = run(list(argv), tmp_path)
    assert code == 2, err
    lines = err.rstrip('\n').split('\n')
    assert len(lines) == 1 and 'Traceback' not in err, err
    return lines[0]


@pytest.fixture(autouse=True)
def _no_dry_run(monkeypatch, ros_domain):
    # The refusals must hold without the dry-run hook; a launch that was not refused
    # would start its processes on this test's own domain.
    monkeypatch.delenv(DRY_RUN_ENV, raising=False)


def test_a_set_typo_is_refused_naming_the_closest_parameters(tmp_path):
    line = refused(tmp_path, 'simulate', '--set', 'position_controller.fipd.kp_scal=[1,1,1]')
    assert line == ("fmfc simulate: error: --set position_controller.fipd.kp_scal: "
                    "position_controller has no parameter 'fipd.kp_scal'; closest: "
                    "fipd.kp_scale, fipd.kd_scale, fuzzy_pid.kp_scale (fmfc params lists them all)")


@pytest.mark.parametrize('command', ['simulate', 'launch'])
def test_a_set_for_a_node_the_graph_does_not_run_is_refused(tmp_path, command):
    line = refused(tmp_path, command, '--set', 'nonode.x=1', *(('--out', 'run') if command ==
                                                              'launch' else ()))
    assert "the graph has no node named 'nonode'; nodes: sim_node, trajectory_generator" in line
    assert not (tmp_path / 'run').exists()


def test_launch_refuses_an_unknown_parameter_before_anything_starts(tmp_path):
    line = refused(tmp_path, 'launch', '--out', 'run', '--set', 'position_controller.nothere=1')
    assert "--set position_controller.nothere: position_controller has no parameter 'nothere'" \
        in line
    assert not (tmp_path / 'run').exists()


@pytest.mark.parametrize('value, reason', [('-5', 'is out of range'), ('0', 'is out of range'),
                                           ('nan', 'is not finite'), ('inf', 'is not finite'),
                                           ('1e400', 'is not finite'), ('x', 'is not a number')])
@pytest.mark.parametrize('command', ['simulate', 'launch', 'table', 'study', 'tune'])
def test_a_duration_must_be_a_positive_finite_number(tmp_path, command, value, reason):
    line = refused(tmp_path, command, '--duration', value)
    assert line == (f'fmfc {command}: error: argument --duration: {value} {reason}; accepted: '
                    'a float in (0, 1e+07] [s]')
    assert not (tmp_path / 'runs').exists()


def test_a_value_out_of_the_specs_range_names_the_parameter_and_the_range(tmp_path):
    line = refused(tmp_path, 'simulate', '--set', 'sim_node.odometry_noise.seed=-1')
    assert line.endswith("--set sim_node: parameter 'odometry_noise.seed' = -1 is out of range; "
                         'accepted: an integer in [0, 2.14748e+09]')


def test_a_block_entry_is_read_by_the_core_before_the_run(tmp_path):
    line = refused(tmp_path, 'simulate', '--set', 'sim_node.scenarios.wind.wnd.mean_m_s=[1,2,3]')
    assert 'unknown parameter(s) scenarios.wind.wnd.mean_m_s' in line
    line = refused(tmp_path, 'simulate', '--set', 'sim_node.scenarios.wind.payload_kg=-1')
    assert "'scenarios.wind.payload_kg' = -1 is out of range" in line


def test_valid_overrides_pass_the_same_checks(tmp_path, monkeypatch):
    monkeypatch.setenv(DRY_RUN_ENV, '1')
    code, err = run(['simulate', '--set', 'position_controller.fipd.kp_scale=[1,1,1]',
                     '--set', 'sim_node.scenarios.wind.payload_kg=0.1', '--noise', '--seed', '3'],
                    tmp_path)
    assert code == 0 and 'dry run' in err, err
    # The bridge runs only with --foxglove: its parameters are known then, and only then.
    code, err = run(['launch', '--foxglove', '--set', 'foxglove_bridge.port=9000', '--noise',
                     '--seed', '3'], tmp_path)
    assert code == 0 and 'dry run' in err, err
    assert "no node named 'foxglove_bridge'" in refused(tmp_path, 'launch', '--set',
                                                         'foxglove_bridge.port=9000')


@pytest.mark.parametrize('argv, message', [
    (('tune', '--jobs', '0'), 'argument --jobs: 0 is out of range; accepted: an integer in [1, 256]'),
    (('table', '--jobs', '-2'), 'argument --jobs: -2 is out of range'),
    (('study', '--seeds', '1'), 'argument --seeds: 1 is out of range; accepted: an integer in [2, 10000]'),
    (('sweep', 'payload', '--values', '-1'),
     "--values -1: override sim_node: parameter 'scenarios.payload.payload_kg' = -1.0 is out of "
     'range; accepted: a float in [0, 100] [kg]'),
    (('sweep', 'wind', '--values', 'nan'), 'argument --values: nan is not a finite number'),
    (('params', '--output', 'missing/parameters.md'), 'directory missing does not exist'),
    (('foxglove-layout', '--output', 'missing/layout.json'), 'directory missing does not exist'),
    (('foxglove-layout', '--namespace', 'a b'), "argument --namespace: a b is not a ROS namespace"),
    (('simulate', '--seed', '3'), '--seed 3 has no effect: odometry noise is off (add --noise'),
    (('launch', '--bag', 'b', '--no-bag'), 'argument --no-bag: not allowed with argument --bag'),
    (('launch', '--real-time-factor', '2'),
     '--real-time-factor 2 applies to --mode realtime only'),
    (('launch', '--mode', 'realtime', '--real-time-factor', '0'),
     'argument --real-time-factor: 0 is out of range; accepted: a float in (0, 1000]'),
    (('launch', '--nodes', 'sim_node,position_contoller'),
     '--nodes position_contoller: the graph runs no node of that name; nodes: sim_node, '
     'trajectory_generator, position_controller, attitude_controller, metrics_recorder'),
    (('launch', '--nodes', 'sim_node'), '--nodes: sim_node and metrics_recorder run on the same host'),
    (('launch', '--nodes', 'position_controller', '--json'),
     "--json prints the run's results, which only the host that runs sim_node has"),
    (('launch', '--nodes', 'attitude_controller', '--no-bag'),
     '--no-bag applies to metrics_recorder, which --nodes leaves to another host'),
    (('launch', '--nodes', 'sim_node,metrics_recorder', '--foxglove'),
     '--foxglove starts foxglove_bridge, which --nodes leaves out'),
    (('launch', '--trajectory', 'external', '--nodes', 'trajectory_generator'),
     '--nodes trajectory_generator: the graph runs no node of that name'),
    (('launch', '--nodes', 'sim_node,sim_node'), 'argument --nodes: sim_node,sim_node names sim_node twice'),
    (('launch', '--nodes', 'sim_node,'), "argument --nodes: sim_node,: '' is not a node name"),
    (('simulate', '--command-delay-ms', '1e308'), 'command_delay_s = 1e+305: must be in [0, 10] s'),
    (('simulate', '--odometry-outage', 'nan:1'), '--odometry-outage: odometry outage nan:1.0'),
    (('table', '--scheduler', 'two words'), 'argument --scheduler: two words is not a scheduler'),
    (('table', '--held-out', 'spiral', '--engine'),
     "--held-out: config/graph.yaml (trajectory_generator): unknown trajectory 'spiral'"),
    (('report', '--readme', 'NOPE.md', '--out', 'r.md'), '--readme NOPE.md: no such file'),
])
def test_each_option_is_checked_before_anything_runs(tmp_path, argv, message):
    line = refused(tmp_path, *argv)
    assert message in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_existing_outputs_are_refused_unless_forced(tmp_path, monkeypatch):
    (tmp_path / 'parameters.md').write_text('old\n')
    assert 'parameters.md exists; pass --force' in refused(tmp_path, 'params', '--output',
                                                           'parameters.md')
    assert run(['params', '--output', 'parameters.md', '--force'], tmp_path)[0] == 0
    assert (tmp_path / 'parameters.md').read_text().startswith('# ')
    (tmp_path / 'study').mkdir()
    (tmp_path / 'study' / 'robustness.md').write_text('old\n')
    assert 'robustness.md exists; pass --force' in refused(tmp_path, 'study', '--out', 'study')
    monkeypatch.setenv(DRY_RUN_ENV, '1')
    assert run(['study', '--out', 'study', '--force'], tmp_path)[0] == 0


def test_tune_help_shows_its_own_default(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(['tune', '--help'])
    text = ' '.join(capsys.readouterr().out.split())
    assert 'position controllers with a tuning grid (default: fipd)' in text
    assert "paper's three" not in text


def test_the_root_namespace_gives_root_topics_in_the_layout(tmp_path):
    assert run(['foxglove-layout', '--namespace', '', '--output', 'layout.json'], tmp_path)[0] == 0
    text = (tmp_path / 'layout.json').read_text()
    assert '"/ground_truth/odometry' in text and '//' not in text.replace('://', '')
    json.loads(text)


def test_the_library_refuses_a_grids_typo_before_the_first_run():
    """A study's, a sweep's or a tuning grid's override goes through the same check."""
    typo = RunSpec(duration_s=1.0, overrides={'position_controller': {'fipd.kp_scal': [1, 1, 1]}})
    with pytest.raises(ParameterError, match="closest: fipd.kp_scale"):
        node_parameters(typo)
    done = []
    with pytest.raises(ParameterError, match="no parameter 'fipd.kp_scal'"):
        run_specs([RunSpec(duration_s=1.0), typo], jobs=1, on_done=lambda i, r: done.append(i))
    assert done == []


def test_plot_labels_tell_runs_apart():
    fipd = {'run': {'controller': 'fipd', 'scenario': 'nominal'}}
    ipd = {'run': {'controller': 'ipd', 'scenario': 'nominal'}}
    assert run_labels([('runs/A/bag', fipd), ('runs/B/bag', ipd)]) == ['fipd nominal',
                                                                       'ipd nominal']
    assert run_labels([('runs/A/bag', fipd), ('runs/B/bag', fipd), ('runs/C/bag', ipd)]) == \
        ['A', 'B', 'ipd nominal']
    # Same run directory name in two places: their paths.
    assert run_labels([('x/A/bag', fipd), ('y/A/bag', fipd)]) == ['x/A/bag', 'y/A/bag']
    assert run_labels([('runs/A/bag', {}), ('runs/B/other', {})]) == ['A', 'other']
