"""The ROS boundary of the data: samples to and from ROS messages (``wire``), straight to
and from CDR bytes (``cdr``), messages from JSON (``from_json``), message classes by type
name and a bag's messages deserialised (``types``).

Imports: ``params``, ``model``, ``bag``; ROS message types and ``rclpy.serialization``
only (no node, no DDS).
"""
