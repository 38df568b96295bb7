"""``python -m fmfc_ros.cli``: the ``fmfc`` entry script."""
import sys

from fmfc_ros.entry import run

sys.exit(run('fmfc', sys.argv[1:]))
