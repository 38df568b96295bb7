"""fmfc_ros: the Fuzzy Model-Free Controller flying a simulated quadrotor, in a ROS 2 node
graph that mirrors RotorS.

One folder per concept, most basic first; each imports only from those before it
(docs/architecture.md lists every module, test/test_architecture.py checks it):

- ``params/``: how a parameter is declared (``Spec``) and read from ``config/`` files.
- ``model/``: the plain facts: samples, rotations, the vehicle, trajectories, metrics.
- ``bag/``: bags as bytes (MCAP, rosbag2 layout).
- ``messages/``: samples to ROS messages and CDR bytes and back.
- ``control/``: the control laws (fuzzy scheduler, iPD / FiPD / Fuzzy PID, attitude PIDs).
- ``sim_node/`` (beside this package): the plant.
- ``loops/``: each law and its supervision, step by step.
- ``foxglove/``: the Foxglove viewer's rules as data.
- ``graph/``: which nodes exist, with which parameters and topics; what a run flies.
- ``engine/``: the loop closed in one process.
- ``offline/``: what a recorded bag gives after the run.
- ``runtime/``: processes and DDS (start, stop, fork, QoS, lockstep, teardown).
- ``nodes/``: the ROS shells.
- ``reproduction/``: the paper's protocol and the reports.
- ``cli/``: the ``fmfc`` command.
- ``executables.py``, ``entry.py``: the programs and their console scripts.
"""
