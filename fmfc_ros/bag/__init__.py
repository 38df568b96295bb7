"""Bags as bytes: rosbag2 directories with one MCAP file, written, read, recovered; what
the recorder records and what ``fmfc bag play`` plays (selection and schedule).

Imports: ``fmfc_ros.params``, ``fmfc_ros.model``, mcap, PyYAML. No ROS: messages stay
CDR bytes here (``fmfc_ros.messages.types`` deserialises them).
"""
