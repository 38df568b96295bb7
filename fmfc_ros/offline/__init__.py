"""What a recorded bag gives after the run: metrics and figures recomputed from it, and its
inputs replayed through another controller.

Imports: the core layers and ``messages`` (message types, ``rclpy.serialization``); no
node, no DDS.
"""
