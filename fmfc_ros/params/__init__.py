"""Declared parameters: ``Spec`` (name, type, range, unit, meaning), the parameter files
of ``config/`` read without rclpy, named blocks with their defaults, topic filters.

Imports: the standard library, PyYAML, ament_index_python (to find the installed
``config/``). No ROS, nothing else of the package.
"""
