"""Installable ament_python package: `pip install .` in a venv, or `colcon build`."""
import runpy
import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'fmfc_ros'
HERE = Path(__file__).resolve().parent

# Every executable of the package (fmfc_ros/executables.py, run by fmfc_ros/entry.py);
# colcon installs them to lib/fmfc_ros (the layout `ros2 run` looks in; no ros2 CLI here
# to run it: test_colcon_build checks the layout). The table is plain data.
sys.path.insert(0, str(HERE))
EXECUTABLES = runpy.run_path(str(HERE / 'fmfc_ros' / 'executables.py'))['EXECUTABLES']
CONSOLE_SCRIPTS = [f'{name} = fmfc_ros.entry:{name}' for name in EXECUTABLES]
# The built-in controllers, in the groups that plugins add to (fmfc_ros/control/builtins.py).
CONTROLLERS = runpy.run_path(str(HERE / 'fmfc_ros' / 'control' / 'builtins.py'))['entry_points']()

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['fmfc_ros', 'fmfc_ros.*', 'sim_node', 'sim_node.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml') + glob('config/*.xml')
                                                + glob('config/*.json'))),
        (f'share/{PACKAGE}/config/vehicles', sorted(glob('config/vehicles/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='fmfc_ros maintainers',
    maintainer_email='fmfc-ros@example.org',
    description='Fuzzy model-free quadrotor control in a RotorS-like ROS 2 graph',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': CONSOLE_SCRIPTS,
        **CONTROLLERS,
    },
)
