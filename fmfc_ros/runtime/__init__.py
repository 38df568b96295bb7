"""Processes and DDS, in one place: how a process starts and stops (``process``, ``stop``),
forking from a warmed interpreter, the shared-memory heal, the Fast DDS profile, domains,
QoS profiles, latched publishers, parameter declaration, the lockstep protocol and
liveness, executors, the teardown watch, the launcher and one graph run.

Nothing outside this folder creates a DDS participant or installs a signal handler.
Imports: the layers above it (``params`` to ``offline``), rclpy. Not the nodes: a
launcher is given the programs it forks (``runtime.programs``).
"""
