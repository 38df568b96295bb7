"""The package's console scripts (``fmfc`` and ``ros2 run fmfc_ros <node>``): each takes
over SIGINT and SIGTERM before anything slow is imported, then imports and runs its
module's ``main`` (``fmfc_ros.runtime.process.run_program``). Keep this module's imports
to the standard library and the runtime's start-up modules."""
from __future__ import annotations

import sys

from fmfc_ros.executables import EXECUTABLES
from fmfc_ros.runtime.process import run_program


def run(executable: str, argv: list[str] | None = None) -> int:
    """Run ``executable``'s ``main``; a stop signal at any point of start-up is exit 0."""
    return run_program(EXECUTABLES[executable], argv)


def _console(executable: str):
    def main() -> int:
        sys.exit(run(executable))
    main.__name__ = executable
    return main


fmfc = _console('fmfc')
sim_node = _console('sim_node')
trajectory_generator = _console('trajectory_generator')
position_controller = _console('position_controller')
attitude_controller = _console('attitude_controller')
metrics_recorder = _console('metrics_recorder')
foxglove_bridge = _console('foxglove_bridge')
fmfc_container = _console('fmfc_container')
