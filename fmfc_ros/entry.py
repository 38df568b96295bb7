"""The package's executables (console scripts): each takes over SIGINT and SIGTERM before
anything slow is imported (``fmfc_ros.runtime.stop``), then imports and runs its module's
``main``. Keep this module's imports to the standard library and ``fmfc_ros.runtime.stop``."""
from __future__ import annotations

import importlib
import sys

from fmfc_ros.runtime import stop
from fmfc_ros.executables import EXECUTABLES


def run(executable: str, argv: list[str] | None = None) -> int:
    """Import ``executable``'s module and run its ``main``; a stop signal at any point of
    start-up ends it with exit code 0."""
    stop.install()
    try:
        with stop.raising():
            # Imported whole, the stop deferred to the end of the import: raised inside it
            # (numpy loading its C extensions), it came out as an ImportError with a
            # traceback and exit code 1 (a fresh-clone run, 0.6 s after the start).
            with stop.deferred():
                module = importlib.import_module(EXECUTABLES[executable])
        return int(module.main(argv) or 0)
    except stop.StopRequested:
        return 0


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
