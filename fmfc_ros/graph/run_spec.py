"""What to fly: a run's choices (controller, trajectory, scenario, duration, overrides, the
engine's timed swaps and disturbances) and the parameters every node of the graph then
holds, the same for the in-process engine and for a graph run. No ROS here."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from fmfc_ros.graph.file import Graph, load_graph
from fmfc_ros.graph.overrides import check_overrides


@dataclass(frozen=True)
class RunSpec:
    """What to fly. ``controller``, ``trajectory`` and ``scenario`` left None take the
    nodes' own defaults (config/); ``overrides`` maps node names to parameter values set
    last. ``trajectory='external'`` (no generator: the references come from other nodes)
    can only be flown over the graph."""

    controller: str | None = None
    trajectory: str | None = None
    scenario: str | None = None
    duration_s: float | None = None          # default: the trajectory's duration
    graph_path: str | Path | None = None
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    record: bool = False                      # keep the time series
    switches: tuple[tuple[float, str], ...] = ()  # (time_s, controller): bumpless swaps
    command_delay_s: float = 0.0              # sim time from odometry to rotor command effect
    #: (start_s, end_s) windows of sim time in which the position controller gets no
    #: odometry (its failsafe flies, as over a graph whose odometry link fails).
    odometry_outages: tuple[tuple[float, float], ...] = ()

    @property
    def external_reference(self) -> bool:
        return self.trajectory == EXTERNAL_TRAJECTORY

    def graph_args(self) -> dict[str, str]:
        return {'trajectory_generator': 'false' if self.external_reference else 'true'}

    def node_overrides(self) -> dict[str, dict[str, Any]]:
        """The run's own values, by node name: the chosen names, then ``overrides``."""
        out: dict[str, dict[str, Any]] = {}
        if self.controller is not None:
            out['position_controller'] = {'controller_type': self.controller}
        if self.trajectory is not None and not self.external_reference:
            out['trajectory_generator'] = {'trajectory': self.trajectory}
        if self.scenario is not None:
            out['sim_node'] = {'scenario': self.scenario}
        for name, values in self.overrides.items():
            out.setdefault(name, {}).update(values)
        return out


#: ``--trajectory external``: fly the references other nodes send (graph only).
EXTERNAL_TRAJECTORY = 'external'


def node_parameters(spec: RunSpec) -> dict[str, dict[str, Any]]:
    """Parameters of every node of the graph for this run, by executable: each node's own
    defaults, the graph file's values, then the run's (checked first: an override naming
    a node or a parameter the graph does not have, or a value out of its range, raises
    ParameterError)."""
    return graph_parameters(load_graph(spec.graph_path, spec.graph_args()), spec)


def graph_parameters(graph: Graph, spec: RunSpec) -> dict[str, dict[str, Any]]:
    """``node_parameters`` for the nodes of ``graph`` (a graph run's, whose args may add
    nodes: the Foxglove bridge)."""
    extras = spec.node_overrides()
    check_overrides(graph, extras)
    return {node.executable: node.run_parameters(extras.get(node.name)) for node in graph.nodes}


def run_names(params: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """The controller, trajectory and scenario a run's parameters select."""
    trajectory = params.get('trajectory_generator', {}).get('trajectory', EXTERNAL_TRAJECTORY)
    return {'controller': params['position_controller']['controller_type'],
            'trajectory': trajectory, 'scenario': params['sim_node']['scenario'],
            'attitude_controller': params['attitude_controller']['controller_type']}
