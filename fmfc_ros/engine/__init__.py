"""The in-process engine: the graph's loop closed in one process with the same loop cores,
giving the graph's numbers bit for bit; the numba kernels it compiles first, batches of
runs, time series, the attitude step response.

Imports: the core layers (``params`` to ``graph``). No ROS.
"""
