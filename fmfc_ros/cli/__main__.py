"""``python -m fmfc_ros.cli``: the ``fmfc`` entry script."""
import sys

from fmfc_ros.runtime.process import run_program

sys.exit(run_program('fmfc_ros.cli', sys.argv[1:]))
