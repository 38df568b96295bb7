"""The ROS shells, as RotorS's nodes: each declares its node type's parameters, converts
messages, calls its loop core and publishes (``sim_node``, ``trajectory_generator``,
``position_controller``, ``attitude_controller``, ``metrics_recorder``,
``foxglove_bridge``, and the bag player).

Imports: ``runtime`` (their life), ``messages``, ``loops`` and the core layers.
"""
