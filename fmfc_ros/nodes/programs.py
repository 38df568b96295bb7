"""The node executables and the module each runs (``main(args=None) -> int``): what
``ros2 run fmfc_ros <name>`` starts, what ``fmfc run NAME`` runs in process, and what a
launcher may fork (``fmfc_ros.runtime.programs.Programs``), with the container that runs
several of them in one process (``fmfc_container``, ``fmfc launch --compose``). Plain
data, no imports: setup.py reads it (through ``fmfc_ros/executables.py``)."""

NODE_EXECUTABLES = {
    'sim_node': 'fmfc_ros.nodes.sim',
    'trajectory_generator': 'fmfc_ros.nodes.trajectory_generator',
    'position_controller': 'fmfc_ros.nodes.position_controller',
    'attitude_controller': 'fmfc_ros.nodes.attitude_controller',
    'metrics_recorder': 'fmfc_ros.nodes.metrics_recorder',
    'foxglove_bridge': 'fmfc_ros.nodes.foxglove_bridge',
    'fmfc_container': 'fmfc_ros.nodes.container',
}
