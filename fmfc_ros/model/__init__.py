"""The plain facts of the package: the samples the loop carries, rotations (ENU world, FLU
body), the vehicle and the world, the control period, the reference trajectories and
their queue, the metrics (ISE, ISCI), a run's summary and provenance.

Imports: ``fmfc_ros.params``, numpy, numba. No ROS.
"""
