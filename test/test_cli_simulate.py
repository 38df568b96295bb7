"""`fmfc simulate` and the entry script's handling of bad input (run as a real process)."""
import json
import subprocess
import sys

import pytest

from fmfc_ros.engine.series import read_series


def fmfc(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', *args], capture_output=True,
                          text=True, timeout=timeout)


def test_simulate_json_prints_one_object_with_the_documented_keys():
    result = fmfc('simulate', '--controller', 'ipd', '--trajectory', 'square', '--scenario',
                  'nominal', '--duration', '12', '--json')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    summary = json.loads(lines[0])
    for key in ('ise', 'isci', 'wall_s', 'sim_s', 'controller', 'trajectory', 'scenario'):
        assert key in summary
    assert summary['controller'] == 'ipd' and summary['sim_s'] == pytest.approx(12.0)
    assert summary['ise'] > 0 and summary['isci'] > 0


def test_simulate_writes_series_and_figure_and_refuses_to_overwrite(tmp_path):
    series, figure = tmp_path / 'run.csv', tmp_path / 'run.png'
    args = ('simulate', '--duration', '8', '--series', str(series), '--plot', str(figure))
    first = fmfc(*args)
    assert first.returncode == 0, first.stderr
    data = read_series(series)
    assert len(data['t_s']) == 800 and 'kp_x' in data and 'thrust_n' in data
    assert figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    again = fmfc(*args)
    assert again.returncode == 2
    assert 'exists; pass --force to overwrite it' in again.stderr
    assert fmfc(*args, '--force').returncode == 0


def test_parquet_series_round_trips(tmp_path):
    path = tmp_path / 'run.parquet'
    assert fmfc('simulate', '--duration', '3', '--series', str(path)).returncode == 0
    assert len(read_series(path)['t_s']) == 300


@pytest.mark.parametrize('args, message', [
    (('simulate', '--scenario', 'storm'), "unknown scenario 'storm'; valid: nominal"),
    (('simulate', '--trajectory', 'spiral'), "unknown trajectory 'spiral'; valid: square"),
    (('simulate', '--controller', 'pid'), "invalid choice: 'pid'"),
    (('simulate', '--bogus'), 'unrecognized arguments: --bogus'),
    (('simulate', '--graph', '/nonexistent/graph.yaml'), 'graph file /nonexistent/graph.yaml not found'),
    (('simulate', '--set', 'position_controller.ipd.kp=[1, 2]', '--controller', 'ipd'),
     "'ipd.kp' = [1, 2] has 2 entries"),
    (('simulate', '--set', 'nodot=3'), 'expected NODE.PARAM=VALUE'),
    (('simulate', '--series', '/nonexistent/dir/x.csv'), 'directory /nonexistent/dir does not exist'),
    (('simulate', '--vehicle', 'blimp'), "'vehicle_name' = 'blimp' is not a vehicle of "),
    (('simulate', '--vehicle', 'blimp'), 'accepted: firefly, hummingbird, pelican or a path'),
    (('simulate', '--nominal-vehicle', '/nonexistent/v.yaml'), "'/nonexistent/v.yaml': no such vehicle file"),
    (('table', '--engine', '--vehicle', 'blimp'), "'blimp' is not a vehicle"),
    (('simulate', '--vehicle', 'firefly', '--set', 'attitude_controller.controller_type=mav_pid'),
     'does not match mav_pid\'s fixed "+" allocation'),
    (('simulate', '--command-delay-ms', '1.5'),
     '--command-delay-ms 1.5: command_delay_s = 0.0015: must be in [0, 10] s and a whole number '
     'of physics periods (1 ms)'),
])
def test_bad_input_gives_one_clear_line_and_exit_code_2(args, message):
    result = fmfc(*args)
    assert result.returncode == 2
    assert message in result.stderr
    assert 'Traceback' not in result.stderr


def test_a_vehicle_file_that_fails_its_checks_is_refused_in_one_line_naming_it(tmp_path):
    from fmfc_ros.params.files import config_path
    text = config_path('vehicles/hummingbird.yaml').read_text()
    bad = tmp_path / 'tri.yaml'
    bad.write_text(text.replace('direction: [-1, 1, -1, 1]', 'direction: [1, 1, -1, 1]'))
    result = fmfc('simulate', '--vehicle', str(bad))
    assert result.returncode == 2 and 'Traceback' not in result.stderr
    assert str(bad) in result.stderr and 'must turn as many rotors each way' in result.stderr


def test_pelican_and_firefly_track_the_square_in_process():
    for vehicle in ('pelican', 'firefly'):
        result = fmfc('simulate', '--vehicle', vehicle, '--json')
        assert result.returncode == 0, result.stderr
        summary = json.loads(result.stdout)
        assert summary['vehicle'] == vehicle and summary['end_reason'] is None
        assert max(summary['max_abs_error_m']) < 0.5
