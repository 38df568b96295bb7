"""The package's executables: name -> module whose ``main(args=None) -> int`` runs it.

setup.py reads this file with ``runpy`` to make the console scripts (``fmfc_ros.entry``),
so keep it free of imports."""

EXECUTABLES = {
    'fmfc': 'fmfc_ros.cli',
    'sim_node': 'fmfc_ros.nodes.sim',
    'trajectory_generator': 'fmfc_ros.nodes.trajectory_generator',
    'position_controller': 'fmfc_ros.nodes.position_controller',
    'attitude_controller': 'fmfc_ros.nodes.attitude_controller',
    'metrics_recorder': 'fmfc_ros.nodes.metrics_recorder',
    'foxglove_bridge': 'fmfc_ros.nodes.foxglove_bridge',
}
