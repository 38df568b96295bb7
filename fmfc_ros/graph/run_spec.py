"""What to fly: a run's choices (controller, trajectory, scenario, duration, overrides, the
engine's timed swaps and disturbances) and the parameters every node of the graph then
holds, the same for the in-process engine and for a graph run. No ROS here."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from fmfc_ros.control.registry import paired_attitude_controller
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
    #: The airframe (``vehicle_name``: config/vehicles/<name>.yaml or a file) of the plant
    #: and, unless ``nominal_vehicle`` says otherwise, of the controllers' model.
    vehicle: str | None = None
    nominal_vehicle: str | None = None

    @property
    def external_reference(self) -> bool:
        return self.trajectory == EXTERNAL_TRAJECTORY

    def graph_args(self) -> dict[str, str]:
        return {'trajectory_generator': 'false' if self.external_reference else 'true'}

    def node_overrides(self) -> dict[str, dict[str, Any]]:
        """The run's own values, by node name: the chosen names, then ``overrides``. A
        position controller designed over an attitude controller of its own (lee) brings
        it along, unless ``overrides`` names one."""
        out: dict[str, dict[str, Any]] = {}
        for node in VEHICLE_NODES:
            chosen = self.nominal_vehicle if node in CONTROLLER_NODES else None
            if chosen or self.vehicle:
                out[node] = {'vehicle_name': chosen or self.vehicle}
        if self.controller is not None:
            out.setdefault('position_controller', {})['controller_type'] = self.controller
            paired = paired_attitude_controller(self.controller)
            if paired is not None:
                out.setdefault('attitude_controller', {})['controller_type'] = paired
        if self.trajectory is not None and not self.external_reference:
            out['trajectory_generator'] = {'trajectory': self.trajectory}
        if self.scenario is not None:
            out.setdefault('sim_node', {})['scenario'] = self.scenario
        for name, values in self.overrides.items():
            out.setdefault(name, {}).update(values)
        return out


#: The nodes of the graph that model the vehicle (``vehicle_name``), and of those the
#: controllers (``nominal_vehicle``).
CONTROLLER_NODES = ('position_controller', 'attitude_controller')
VEHICLE_NODES = ('sim_node',) + CONTROLLER_NODES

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


def check_rotor_counts(params: Mapping[str, Mapping[str, Any]]) -> None:
    """Refuse, before anything flies, a graph whose attitude controller models another
    rotor count than the plant (``--nominal-vehicle`` of another layout): the simulator
    would refuse every command. ParameterError naming both airframes."""
    from fmfc_ros.params.files import ParameterError
    sim, attitude = params.get('sim_node'), params.get('attitude_controller')
    if sim is None or attitude is None:
        return
    counts = [len(p.get('vehicle.rotors.angle_rad', ())) for p in (sim, attitude)]
    if counts[0] != counts[1]:
        raise ParameterError(
            f"the attitude controller's vehicle ({attitude.get('vehicle_name')!r}) has "
            f"{counts[1]} rotors and the plant's ({sim.get('vehicle_name')!r}) {counts[0]}: "
            'command/motor_speed needs one entry per rotor of the plant (a nominal vehicle '
            'of the same rotor count, or --vehicle alone)')


def run_names(params: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """The controller, trajectory and scenario a run's parameters select."""
    trajectory = params.get('trajectory_generator', {}).get('trajectory', EXTERNAL_TRAJECTORY)
    return {'vehicle': params['sim_node']['vehicle_name'],
            'controller': params['position_controller']['controller_type'],
            'trajectory': trajectory, 'scenario': params['sim_node']['scenario'],
            'attitude_controller': params['attitude_controller']['controller_type']}
