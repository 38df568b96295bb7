"""The loops around the control laws, step by step, with no ROS in them.

``PositionLoop``, ``AttitudeLoop`` and ``PlantLoop`` hold what happens at each odometry
sample and each clock instant (the reference in force, failsafes on stale inputs, safe
and hold commands on refused input, bumpless swaps, sub-steps, command delay, safety
limits). The node shells (``fmfc_ros.nodes``) convert messages and call them; the
in-process engine (``fmfc_ros.engine.flight``) calls them directly, so the two fly the same
steps and give the same numbers (docs/architecture.md). ``ReferenceLoop`` is the
trajectory generator's: which references go out at each tick of the clock.

Imports: ``params``, ``model``, ``control``, ``sim_node``. No ROS.
"""
from fmfc_ros.loops.events import LoopEvent

__all__ = ['LoopEvent']
