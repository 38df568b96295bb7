"""The plant, without ROS: the rigid body and its RK4 step, RotorS's motor, aerodynamic,
wind and odometry-sensor models, ground contact, safety limits, the scenarios, the plant
built from the simulator's parameters, and how the simulator advances time (mode,
duration, lockstep settings, real-time pacing, timing statistics).

The ROS node around it is ``fmfc_ros.nodes.sim``; the in-process engine flies the same
plant through ``fmfc_ros.loops.plant``. Imports: ``fmfc_ros.params``, ``fmfc_ros.model``,
numpy, numba. No ROS.
"""
