"""The package's executables: name -> module whose ``main(args=None) -> int`` runs it
(``fmfc`` and the nodes). setup.py reads this file to make the console scripts
(``fmfc_ros.entry``); keep its imports to plain data."""
from fmfc_ros.nodes.programs import NODE_EXECUTABLES

EXECUTABLES = {'fmfc': 'fmfc_ros.cli', **NODE_EXECUTABLES}
