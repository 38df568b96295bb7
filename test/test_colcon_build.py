"""`colcon build` of the package against the venv's ament prefix gives the ROS layout."""
import os
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def console_scripts() -> list[str]:
    """The executables setup.py installs (fmfc_ros/executables.py)."""
    return list(runpy.run_path(str(REPO / 'fmfc_ros' / 'executables.py'))['EXECUTABLES'])


def test_colcon_build_installs_executables_index_marker_and_config(tmp_path):
    src = tmp_path / 'src' / 'fmfc_ros'
    src.mkdir(parents=True)
    for name in ('package.xml', 'setup.py', 'setup.cfg'):
        shutil.copy(REPO / name, src / name)
    for name in ('resource', 'config', 'fmfc_ros', 'sim_node'):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns('__pycache__'))
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, PYTHONWARNINGS='ignore')
    colcon = Path(sys.executable).parent / 'colcon'
    result = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src', '--build-base', 'build',
         '--install-base', 'install', '--event-handlers', 'console_direct-'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    install = tmp_path / 'install' / 'fmfc_ros'
    lib = install / 'lib' / 'fmfc_ros'
    expected = console_scripts()
    assert 'fmfc' in expected
    for exe in expected:
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), f'{exe} not in {lib}'
    marker = install / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'fmfc_ros'
    assert marker.is_file()
    share_config = install / 'share' / 'fmfc_ros' / 'config'
    assert sorted(p.name for p in share_config.iterdir()) == \
        sorted(p.name for p in (REPO / 'config').iterdir())
    assert (install / 'share' / 'fmfc_ros' / 'package.xml').is_file()
