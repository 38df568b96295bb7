"""Which programs a launcher may fork from its own warmed interpreter instead of starting
them afresh, and how a forked child runs one: given by the caller (the node executables,
``fmfc_ros.nodes.programs``), so that the runtime never imports the nodes it starts. No
ROS here."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


@dataclass(frozen=True)
class Programs:
    """``modules``: executable name -> the module its console script runs."""

    modules: Mapping[str, str]

    def __contains__(self, executable: str) -> bool:
        return executable in self.modules

    def run(self, executable: str) -> int:
        """What a forked child does: the program's ``main``, as its console script would."""
        from fmfc_ros.runtime.process import run_program
        return run_program(self.modules[executable])
