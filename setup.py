"""Installable ament_python package: `pip install .` in a venv, or `colcon build`."""
from glob import glob

from setuptools import setup

PACKAGE = 'fmfc_ros'

# Every executable of the package; colcon installs them to lib/fmfc_ros for `ros2 run`.
CONSOLE_SCRIPTS = [
    'fmfc = fmfc_ros.cli:main',
    'sim_node = sim_node.node:main',
    'trajectory_generator = fmfc_ros.nodes.trajectory_generator:main',
    'position_controller = fmfc_ros.nodes.position_controller:main',
    'attitude_controller = fmfc_ros.nodes.attitude_controller:main',
    'metrics_recorder = fmfc_ros.nodes.metrics_recorder:main',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[
        'fmfc_ros',
        'fmfc_ros.control',
        'fmfc_ros.nodes',
        'fmfc_ros.bag',
        'sim_node',
    ],
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml') + glob('config/*.xml'))),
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
    },
)
