"""One run over the node graph, as a library call: ``fmfc launch``, ``fmfc table``, the
studies, the benchmarks and the tests all fly the graph through ``GraphRun`` and get one
``RunSummary``, the type the in-process engine returns too.

A run is a ``RunSpec`` (what to fly, as for the engine) and ``GraphOptions`` (how: mode,
namespace, DDS domain, bag, priorities). ``GraphRun`` writes each node's run values as its
last params file (``<out>/params/<node>.params.yaml``), the run's description
(``<out>/run_config.json``, stored in the bag), starts the five processes
(``fmfc_ros.runtime.launcher``) and reads the recorder's summary and the simulator's statistics
when they are done.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, TextIO

from fmfc_ros.graph.fleet import (Fleet, check_fleet, fleet_graph, is_vehicle_sim_parameter,
                                  vehicle_sim_parameters)
from fmfc_ros.graph.run_spec import RunSpec, check_rotor_counts, node_parameters, run_names
from fmfc_ros.graph.file import Graph, load_graph
from fmfc_ros.graph.overrides import check_overrides
from fmfc_ros.runtime.domains import checked_domain_id
from fmfc_ros.runtime.launcher import GraphProcesses, LaunchResult, fifo_priority_problem
from fmfc_ros.runtime.programs import Programs
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec
from fmfc_ros.model.summary import FleetSummary, RunSummary
from fmfc_ros.model.trajectories import trajectory_from_params

MODES = ('lockstep', 'realtime')
#: A fleet's start handshake topic: every node's report reaches the one simulator.
FLEET_READY_TOPIC = '/lockstep/ready'
#: Real time: a controller goes on with the partner input it has at the next message
#: (1 ms) instead of waiting, which would add the wait to its loop's delay
#: (docs/graph.md, "Time"). Lockstep keeps the nodes' own (long) default.
REALTIME_INPUT_TIMEOUT_S = 0.001


@dataclass(frozen=True)
class GraphOptions:
    mode: str = 'lockstep'
    real_time_factor: float | None = None
    namespace: str = 'hummingbird'
    domain_id: int | None = None
    #: Record a bag (at ``bag_path``, default ``<out>/bag``).
    record: bool = True
    bag_path: Path | None = None
    #: Replace an existing bag.
    force: bool = False
    #: Real time: SCHED_FIFO priority of the loop nodes (0: normal scheduling).
    rt_priority: int = 20
    #: Serve the flight to Foxglove: ``(host, port)`` of the bridge's WebSocket server
    #: (None: no bridge).
    foxglove: tuple[str, int] | None = None
    #: Let the bridge's clients steer on any address (its client_control: allow), not
    #: only on loopback.
    foxglove_control: bool = False
    #: How node processes start (fmfc_ros.runtime.launcher): ``exec`` each console script, or
    #: ``fork`` them from this process (``fmfc launch``; only where this process never
    #: initialises rclpy itself).
    spawn: str = 'exec'
    #: The programs that may be forked (``Programs(fmfc_ros.nodes.programs.NODE_EXECUTABLES)``).
    programs: Programs | None = None
    #: Which nodes share a process (``fmfc_ros.graph.composition``: none, vehicle, all).
    compose: str = 'none'
    #: The names of the nodes this host starts (None: all of them); the others run on
    #: other hosts, on the same domain (docs/distributed.md).
    nodes: tuple[str, ...] | None = None
    output: TextIO | None = None          # where the nodes' logs go (None: nowhere)
    keep_lines: bool = False              # keep the logs in LaunchResult.lines


#: ``GraphOptions.rt_priority`` (``fmfc launch --rt-priority``).
RT_PRIORITY_SPEC = Spec('rt_priority', 'int', 'real time: SCHED_FIFO priority of the loop '
                        'nodes, 0 for normal scheduling', low=0, high=99)


class GraphRunError(RuntimeError):
    """The run failed: a node crashed, refused its configuration, or wrote no summary."""

    def __init__(self, message: str, result: LaunchResult | None = None) -> None:
        super().__init__(message)
        self.result = result


def scheduling_prefixes(mode: str, priority: int,
                        warn: Callable[[str], None] | None = None) -> dict[str, str]:
    """Real time: the graph args that run the loop nodes under SCHED_FIFO at ``priority``
    and the trajectory generator and recorder 10 below it (at least 1), where the OS
    permits it; otherwise say once why not and run them at normal priority."""
    none = {'loop_prefix': '', 'support_prefix': ''}
    RT_PRIORITY_SPEC.check(priority, 'real-time priority')
    if mode != 'realtime' or not priority:
        return none
    problem = fifo_priority_problem(priority)
    if problem:
        if warn is not None:
            warn(f'the control loop runs at normal priority: chrt --fifo {priority} is not '
                 f'permitted here ({problem}); expect a longer and more variable loop delay '
                 '(docs/graph.md, "Time"); --rt-priority 0 silences this')
        return none
    return {'loop_prefix': f'chrt --fifo {priority}',
            'support_prefix': f'chrt --fifo {max(1, priority - 10)}'}


def graph_arguments(spec: RunSpec, options: GraphOptions,
                    warn: Callable[[str], None] | None = None) -> dict[str, str]:
    """The graph file's args for this run (which nodes run, their namespace and prefixes)."""
    return {**spec.graph_args(), 'namespace': options.namespace,
            **({'foxglove': 'true'} if options.foxglove else {}),
            **scheduling_prefixes(options.mode, options.rt_priority, warn)}


def run_graph(spec: RunSpec, options: GraphOptions) -> Graph:
    """The graph a ``GraphRun(spec, ..., options)`` would start, read without writing
    anything (for checks before a run: ``fmfc launch``)."""
    return load_graph(spec.graph_path, graph_arguments(spec, options))


def _stderr(message: str) -> None:
    print(f'fmfc launch: {message}', file=sys.stderr)


class GraphRun:
    """The processes and files of one graph run (see the module docstring)."""

    def __init__(self, spec: RunSpec, out: Path, options: GraphOptions = GraphOptions(),
                 warn: Callable[[str], None] = _stderr, fleet: Fleet | None = None) -> None:
        """``fleet``: fly every vehicle of it in one world (``fmfc_ros.graph.fleet``), each
        with ``spec``'s choices where its entry makes none."""
        if options.mode not in MODES:
            raise ParameterError(f'mode {options.mode!r}; accepted: {", ".join(MODES)}')
        if spec.graph_path is not None and not Path(spec.graph_path).is_file():
            raise ParameterError(f'graph file {spec.graph_path} not found')
        if options.domain_id is not None:
            checked_domain_id(options.domain_id)
        self.spec = spec
        self.options = options
        self.out = Path(out)
        self.summary_path = self.out / 'summary.json'
        self.stats_path = self.out / 'sim_stats.json'
        self.log_path = self.out / 'launch.log'   # every node's output (launcher.py)
        self.config_path = self.out / 'run_config.json'
        self.bag_path = (None if not options.record else
                         Path(options.bag_path) if options.bag_path else self.out / 'bag')
        graph_args = graph_arguments(spec, options, warn)
        self.fleet = fleet
        single: Graph = load_graph(spec.graph_path, graph_args)
        #: Each vehicle's own run, by its name (one vehicle: the run's, under '').
        self.vehicle_specs = ({'': spec} if fleet is None
                              else dict(zip(fleet.names, check_fleet(fleet, spec))))
        self.graph: Graph = single if fleet is None else fleet_graph(single, fleet)
        #: A fleet vehicle's own plant parameters (its vehicle file), by its name.
        self._vehicle_sim = {} if fleet is None else {
            name: {k: v for k, v in node_parameters(vspec)['sim_node'].items()
                   if is_vehicle_sim_parameter(k)}
            for name, vspec in self.vehicle_specs.items()}
        self.extra = self._run_values()
        self.parameters = {node.key: node.run_parameters(self.extra.get(node.key))
                           for node in self.graph.nodes}
        #: Each vehicle's parameters by executable (its nodes', and the simulator's for it).
        self.vehicle_parameters = {name: self._vehicle_parameters(name) for name in self.vehicle_specs}
        for params in self.vehicle_parameters.values():
            check_rotor_counts(params)
        self.vehicle_names = {name: run_names(params)
                              for name, params in self.vehicle_parameters.items()}
        self.names = next(iter(self.vehicle_names.values()))
        self.duration_s = self.parameters[self._sim().key]['duration_s']
        #: The nodes started here: all, or this host's share (``GraphOptions.nodes``).
        self.local_graph = self.graph if options.nodes is None else self.graph.only(options.nodes)
        self._write_run_config(graph_args)
        self.processes = GraphProcesses(self.local_graph, self.out / 'params', self.extra,
                                        domain_id=options.domain_id, output=options.output,
                                        keep_lines=options.keep_lines,
                                        log_path=self.log_path, spawn=options.spawn,
                                        programs=options.programs,
                                        compose=options.compose)

    def _sim(self):
        return self.graph.node_by_executable('sim_node')

    def _vehicle_parameters(self, vehicle: str) -> dict[str, dict[str, Any]]:
        """One vehicle's parameters by executable: its own nodes' and, for sim_node, the
        simulator's values for it (what the engine's would hold)."""
        out = {}
        for node in self.graph.nodes:
            if node.namespace == vehicle or self.fleet is None:
                out[node.executable] = self.parameters[node.key]
            elif node.executable == 'sim_node':
                out[node.executable] = vehicle_sim_parameters(
                    self.parameters[node.key], self._vehicle_sim[vehicle], vehicle)
        return out

    def _write_vehicle_files(self) -> list[str]:
        """A fleet: each vehicle's file of ``fleet.vehicle_files`` (``<out>/vehicles/``)."""
        import yaml
        directory = self.out / 'vehicles'
        directory.mkdir(parents=True, exist_ok=True)
        paths = []
        for vehicle in self.vehicle_specs:
            path = directory / f'{vehicle}.sim.yaml'
            body = {'/**/sim_node': {'ros__parameters': self._vehicle_sim[vehicle]}}
            path.write_text(yaml.safe_dump(body, default_flow_style=None, sort_keys=False))
            paths.append(str(path.resolve()))
        return paths

    def _run_values(self) -> dict[str, dict[str, Any]]:
        """Each node's values for this run, by node name: the run's files and mode, then
        the spec's choices and overrides (``--set``), which win."""
        spec, options = self.spec, self.options
        sim = self._sim()
        recorder = self.graph.node_by_executable('metrics_recorder')
        extra: dict[str, dict[str, Any]] = {node.key: {} for node in self.graph.nodes}
        from fmfc_ros.graph.node_types import node_type
        participants = [n for n in self.graph.nodes if n is not sim
                        and node_type(n.executable).lockstep_participant]
        extra[sim.key].update({
            'mode': options.mode, 'stats_path': str(self.stats_path.resolve()),
            'lockstep.participants': [n.fqn if self.fleet else n.name for n in participants]})
        if self.fleet is not None:
            # One world: the simulator in the root namespace hears every node's start
            # report on one topic, and steps every vehicle of the fleet.
            for node in self.graph.nodes:
                extra[node.key]['topics.lockstep_ready'] = FLEET_READY_TOPIC
            extra[sim.key].update({'fleet.vehicles': list(self.fleet.names),
                                   'fleet.vehicle_files': self._write_vehicle_files()})
            extra[recorder.key]['fleet.vehicles'] = list(self.fleet.names)
            if options.foxglove is not None:
                bridge = self.graph.node_by_executable('foxglove_bridge')
                extra[bridge.key].update({
                    'fleet.vehicles': list(self.fleet.names),
                    'fleet.airframes': [self._vehicle_sim[v]['vehicle_name']
                                        for v in self.fleet.names]})
        if options.foxglove is not None:
            bridge = self.graph.node_by_executable('foxglove_bridge')
            extra[bridge.name].update({'host': options.foxglove[0], 'port': options.foxglove[1]})
            if spec.vehicle is not None:
                extra[bridge.name]['vehicle_name'] = spec.vehicle   # the airframe it draws
            if options.foxglove_control:
                extra[bridge.name]['client_control'] = 'allow'
        if options.real_time_factor is not None:
            extra[sim.name]['real_time_factor'] = options.real_time_factor
        extra[recorder.key].update({
            'summary_path': str(self.summary_path.resolve()),
            'bag_path': str(self.bag_path.resolve()) if self.bag_path else '',
            'run_config_path': str(self.config_path.resolve())})
        if options.force and self.bag_path is not None:
            extra[recorder.key]['bag_overwrite'] = True
        if options.mode == 'realtime':
            for node in self.graph.nodes:
                if node.executable in ('position_controller', 'attitude_controller'):
                    extra[node.key]['input_timeout_s'] = REALTIME_INPUT_TIMEOUT_S
        if self.fleet is None:
            chosen = spec.node_overrides()
            check_overrides(self.graph, chosen)
        else:
            # Each vehicle's nodes take its run's values (checked by check_fleet); the
            # world's nodes the run's (the simulator's vehicle values come from the files).
            chosen = {}
            for node in self.graph.nodes:
                own = self.vehicle_specs.get(node.namespace)
                values = (own or spec).node_overrides().get(node.name, {})
                if own is None and node.executable == 'sim_node':
                    values = {k: v for k, v in values.items() if not is_vehicle_sim_parameter(k)}
                    values['duration_s'] = next(iter(self.vehicle_specs.values())).duration_s
                chosen[node.key] = values
        for key, values in chosen.items():
            extra[key].update(values)
        if extra[sim.key].get('duration_s') is None:
            extra[sim.key]['duration_s'] = self._default_duration(extra)
        return extra

    def _default_duration(self, extra) -> float:
        """The trajectory's duration; with an external reference, until stopped (0)."""
        if self.spec.duration_s is not None:
            return float(self.spec.duration_s)
        if self.spec.external_reference:
            return 0.0
        node = self.graph.node_by_executable('trajectory_generator')
        params = node.run_parameters(extra.get(node.key))
        return trajectory_from_params(params['trajectory'], params, str(self.graph.path)).duration_s

    def _write_run_config(self, graph_args: Mapping[str, str]) -> None:
        """What the bag stores about how the run was made: the run, and every node's
        parameters as the graph gives them (the recorder adds its own live values)."""
        from fmfc_ros.model.provenance import provenance
        fleet = ({} if self.fleet is None else
                 {'fleet': {name: names for name, names in self.vehicle_names.items()}})
        config: dict[str, Any] = {'run': {**self.names, **fleet, 'mode': self.options.mode,
                                          'namespace': self.options.namespace,
                                          'compose': self.options.compose,
                                          'duration_s': self.duration_s,
                                          'graph': str(self.graph.path),
                                          **{k: v for k, v in graph_args.items()},
                                          **provenance()}}
        for node in self.graph.nodes:
            config[f'parameters{node.fqn}'] = self.parameters[node.key]
        self.out.mkdir(parents=True, exist_ok=True)
        self.config_path.write_text(json.dumps(config, indent=2, default=str) + '\n')

    # -- running ---------------------------------------------------------------------------
    def start(self) -> None:
        self.processes.start()

    def wait(self, timeout_s: float | None = None) -> LaunchResult:
        return self.processes.wait(timeout_s)

    def _last_lines(self, failed: Mapping[str, int], count: int = 5) -> str:
        """The last lines each failed node logged (from launch.log), to quote in the error."""
        if not failed or not self.log_path.is_file():
            return ''
        lines = self.log_path.read_text(errors='replace').splitlines()
        quoted = []
        for name in failed:
            mine = [line for line in lines if line.startswith(f'[{name}] ')]
            quoted += mine[-count:]
        return ''.join(f'\n  {line}' for line in quoted) + f'\n(all nodes\' logs: {self.log_path})'

    def summary(self, result: LaunchResult) -> RunSummary:
        """The run's summary from the recorder's and the simulator's files; raises
        GraphRunError if the run failed or wrote none (or the simulator runs on another host)."""
        if not any(n.executable == 'sim_node' for n in self.local_graph.nodes) and not result.failed:
            raise GraphRunError('this host runs no sim_node: the run\'s summary is written on '
                                'the host that does', result)
        if not result.ok or not self.summary_path.is_file():
            failed = ', '.join(f'{name} ({describe_exit(code)})'
                               for name, code in result.failed.items())
            raise GraphRunError(f'the run failed: {failed or "no summary was written"}; '
                                f'outputs in {self.out}{self._last_lines(result.failed)}',
                                result)
        recorded = json.loads(self.summary_path.read_text())
        stats = json.loads(self.stats_path.read_text()) if self.stats_path.is_file() else {}
        if self.fleet is None:
            return self._vehicle_summary('', recorded, recorded, stats, result)
        vehicles = {name: self._vehicle_summary(name, recorded['vehicles'][name], recorded,
                                                stats, result)
                    for name in self.fleet.names}
        return FleetSummary(vehicles, stats.get('end_reason'),
                            stats.get('sim_s', 0.0), result.wall_s, self.options.mode,
                            str(self.out), recorded.get('bag'))

    def _vehicle_summary(self, vehicle: str, figures: Mapping[str, Any],
                         recorded: Mapping[str, Any], stats: Mapping[str, Any],
                         result: LaunchResult) -> RunSummary:
        """One vehicle's summary: its figures (the recorder's), the simulator's counts for
        it (a fleet's ``/<vehicle>/`` topics) and the run's end."""
        dropped = dropped_messages(recorded, stats)
        refused = sum(recorded.get('refused', {}).values())
        if vehicle:
            dropped = {t: n for t, n in dropped.items() if t.startswith(f'/{vehicle}/')}
            refused = stats.get('commands_refused_by_vehicle', {}).get(vehicle, 0)
        else:
            refused += stats.get('commands_refused', 0)
        return RunSummary(
            ise=figures['ise'], isci=figures['isci'],
            rms_error_m=tuple(figures['rms_error_m']),
            max_abs_error_m=tuple(figures['max_abs_error_m']), samples=figures['samples'],
            sim_s=stats.get('sim_s', figures['duration_s']), wall_s=result.wall_s,
            rejected_inputs=refused, end_reason=stats.get('end_reason'), mode=self.options.mode,
            out=str(self.out), bag=recorded.get('bag'), dropped=dropped,
            **self.vehicle_names[vehicle])

    def fly(self, timeout_s: float | None = None) -> RunSummary:
        """Start, wait for the end, and summarise."""
        self.start()
        return self.summary(self.wait(timeout_s))


def fly(spec: RunSpec, out: Path, options: GraphOptions = GraphOptions(),
        timeout_s: float | None = None) -> RunSummary:
    """One graph run to its end (``fmfc launch`` without the printing)."""
    return GraphRun(spec, out, options).fly(timeout_s)


def describe_exit(code: int) -> str:
    import signal
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exit code {code}'


def dropped_messages(summary: Mapping[str, Any], stats: Mapping[str, Any]) -> dict[str, int]:
    """Per simulator topic, how many published messages the recorder did not receive."""
    topics = summary.get('topics', {})
    return {t: n - topics[t]['received'] for t, n in stats.get('published', {}).items()
            if t in topics and topics[t]['received'] < n}
