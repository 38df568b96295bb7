"""The Foxglove viewer's rules as data: the 3D scene of a flight, the bridge's rules
(address, served topics, client publishing, parameter access) and the layout of a live
flight. The bridge node itself is ``fmfc_ros.nodes.foxglove_bridge``.

Imports: ``params``, ``model``, the foxglove SDK's layout types. No ROS.
"""
