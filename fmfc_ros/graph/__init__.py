"""The node graph as data: every node's parameters (gathered from the modules that read
them) and where their defaults live, topic names and QoS settings, the graph file, what a
run flies (``RunSpec``) and the parameter reference.

Imports: every core layer above it (``params`` to ``foxglove``). No ROS.
"""
