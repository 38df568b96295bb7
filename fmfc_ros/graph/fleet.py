"""A fleet: many vehicles in one world, as RotorS spawns several MAVs, each under its own
namespace with its own controllers. No ROS here.

One simulator owns ``/clock`` and steps every vehicle; each vehicle's trajectory
generator, position and attitude controllers run under ``/<name>`` with parameters of
their own (airframe, controller, trajectory, gains); the recorder records the whole
world in one bag. A fleet comes from a fleet file or from ``--vehicles N``:

```yaml
fleet:
  vehicles:
  - name: hummingbird_0          # the namespace: a ROS name token
    airframe: hummingbird        # config/vehicles/<airframe>.yaml (default: the run's)
    controller: fipd             # default: the run's --controller
    trajectory: square           # default: the run's --trajectory
    offset_m: [0.0, 0.0, 0.0]    # formation offset: start and trajectory shifted by it
    set:                         # optional: this vehicle's own parameter values
      position_controller: {fipd.kp_xy: 2.0}
```

Every vehicle's run is a ``RunSpec`` of its own (``Fleet.run_specs``), so the engine flies
each vehicle with the loop cores of a one-vehicle run and the graph gives each node the
parameters the engine's would hold: per vehicle, graph == engine bit for bit.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence


from fmfc_ros.graph.composition import VEHICLE_EXECUTABLES
from fmfc_ros.graph.file import Graph
from fmfc_ros.graph.run_spec import RunSpec, check_rotor_counts, node_parameters
from fmfc_ros.params.files import ParameterError, config_path, params_for_node, read_yaml_file
from fmfc_ros.params.spec import Spec, read_params

#: The nodes each vehicle has of its own (``VEHICLE_EXECUTABLES``); the others (simulator,
#: recorder, bridge) are the world's, one each, in the root namespace.

#: The simulator's parameters that belong to one vehicle (what a vehicle file of
#: ``fleet.vehicle_files`` may hold); every other one is the world's (time, rates, the
#: lockstep protocol, the world's constants, the separation).
VEHICLE_SIM_PREFIXES = ('vehicle_name', 'vehicle.', 'scenario', 'initial_position_m',
                        'initial_yaw_rad', 'odometry_noise.', 'safety.geofence_',
                        'safety.max_tilt_rad')

#: What ``--vehicles N`` builds (config/fleet.yaml).
SHORTHAND_SPECS = (
    Spec('fleet.spacing_m', 'float', '--vehicles N: the formation\'s grid spacing (ceil(sqrt N) '
         'vehicles a row, along x, rows along y)', 'm', low=0.0, low_open=True, high=100.0),
)

#: A vehicle's name: one ROS name token (letters, digits, underscores, not a digit first,
#: no double underscore), so that it is a valid namespace.
_NAME = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')

_ENTRY_KEYS = ('name', 'airframe', 'controller', 'trajectory', 'offset_m', 'set')


def is_vehicle_sim_parameter(name: str) -> bool:
    return name.startswith(VEHICLE_SIM_PREFIXES)


@dataclass(frozen=True)
class FleetVehicle:
    """One vehicle of a fleet; None takes the run's choice."""

    name: str
    #: The formation offset (m, world ENU): the start and the trajectory moved by it.
    offset_m: tuple[float, float, float]
    airframe: str | None = None
    controller: str | None = None
    trajectory: str | None = None
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class Fleet:
    vehicles: tuple[FleetVehicle, ...]
    #: Where it came from (a fleet file, ``--vehicles N``), for the messages.
    source: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.vehicles)

    def run_specs(self, base: RunSpec) -> tuple[RunSpec, ...]:
        """Each vehicle's own run: ``base`` with the vehicle's airframe, controller,
        trajectory and overrides, its start and its trajectory shifted by its offset."""
        start = node_parameters(base)['sim_node']['initial_position_m']
        specs = []
        for v in self.vehicles:
            overrides = {node: dict(values) for node, values in base.overrides.items()}
            if any(v.offset_m):
                overrides.setdefault('sim_node', {})['initial_position_m'] = [
                    float(s) + float(o) for s, o in zip(start, v.offset_m)]
                overrides.setdefault('trajectory_generator', {})['trajectory_offset_m'] = list(v.offset_m)
            for node, values in v.overrides.items():
                overrides.setdefault(node, {}).update(values)
            specs.append(dataclasses.replace(
                base, overrides=overrides,
                controller=v.controller or base.controller,
                trajectory=v.trajectory or base.trajectory,
                vehicle=v.airframe or base.vehicle,
                nominal_vehicle=base.nominal_vehicle if not v.airframe else None))
        return tuple(specs)


# -- reading and checking ----------------------------------------------------------------
def _entry_error(source: str, i: int, name: Any, rule: str) -> ParameterError:
    who = f'vehicles[{i}]' + (f' ({name!r})' if isinstance(name, str) and name else '')
    return ParameterError(f'{source}: {who}: {rule}')


def _vehicle(source: str, i: int, entry: Any) -> FleetVehicle:
    if not isinstance(entry, Mapping):
        raise _entry_error(source, i, None, 'each vehicle is a mapping with '
                           f'{", ".join(_ENTRY_KEYS)}')
    name = entry.get('name')
    unknown = sorted(set(entry) - set(_ENTRY_KEYS))
    if unknown:
        raise _entry_error(source, i, name, f'unknown key(s) {", ".join(map(str, unknown))}; '
                           f'accepted: {", ".join(_ENTRY_KEYS)}')
    if not isinstance(name, str) or not _NAME.match(name) or '__' in name:
        raise _entry_error(source, i, name, f'name {name!r} is not a valid ROS namespace: one '
                           'token of letters, digits and underscores, not starting with a digit, '
                           'without a double underscore')
    for key in ('airframe', 'controller', 'trajectory'):
        if entry.get(key) is not None and not isinstance(entry[key], str):
            raise _entry_error(source, i, name, f'{key} must be a string')
    offset = entry.get('offset_m', [0.0, 0.0, 0.0])
    if (not isinstance(offset, (list, tuple)) or len(offset) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                       and math.isfinite(x) and abs(x) <= 1e4 for x in offset)):
        raise _entry_error(source, i, name, f'offset_m {offset!r} must be 3 finite numbers in '
                           '[-1e4, 1e4] m')
    overrides = entry.get('set', {}) or {}
    if not isinstance(overrides, Mapping) or not all(
            isinstance(v, Mapping) for v in overrides.values()):
        raise _entry_error(source, i, name, 'set must map node names to {parameter: value}')
    return FleetVehicle(name, tuple(float(x) for x in offset), entry.get('airframe'),
                        entry.get('controller'), entry.get('trajectory'),
                        {str(k): dict(v) for k, v in overrides.items()})


def load_fleet(path: str | Path) -> Fleet:
    """A fleet file (see the module docstring); ParameterError naming the file and entry."""
    path = Path(path)
    source = f'fleet file {path}'
    doc = read_yaml_file(path, 'fleet file', source)
    vehicles = doc.get('fleet', {}).get('vehicles') if isinstance(doc, Mapping) and isinstance(
        doc.get('fleet'), Mapping) else None
    if not isinstance(vehicles, list) or not vehicles:
        raise ParameterError(f'{source}: expected "fleet: vehicles:" with a list of at least one '
                             'vehicle')
    return Fleet(tuple(_vehicle(source, i, e) for i, e in enumerate(vehicles)), source)


def shorthand_fleet(count: int, airframe: str | None, files: Sequence[Path] | None = None) -> Fleet:
    """``--vehicles N``: N vehicles of the run's airframe named ``<airframe>_<i>`` (RotorS's
    ``mav_name`` style), on a grid ``fleet.spacing_m`` apart (config/fleet.yaml)."""
    VEHICLES_SPEC.check(count, '--vehicles')
    files = list(files) if files else [config_path('fleet.yaml')]
    spacing = read_params(SHORTHAND_SPECS, params_for_node(files, '/fleet'),
                          ', '.join(map(str, files)), allow_unknown=True)['fleet.spacing_m']
    prefix = Path(airframe).stem if airframe else default_airframe()
    columns = math.ceil(math.sqrt(count))
    vehicles = tuple(FleetVehicle(f'{prefix}_{i}', offset_m=(spacing * (i % columns),
                                                               spacing * (i // columns), 0.0))
                     for i in range(count))
    return Fleet(vehicles, f'--vehicles {count}')


#: ``--vehicles N``.
VEHICLES_SPEC = Spec('vehicles', 'int', 'a fleet of this many vehicles of the run\'s airframe',
                     low=1, high=100)


def default_airframe() -> str:
    """config/vehicle.yaml's vehicle_name."""
    return str(params_for_node([config_path('vehicle.yaml')], '/sim_node')['vehicle_name'])


def check_fleet(fleet: Fleet, base: RunSpec) -> tuple[RunSpec, ...]:
    """Every rule a fleet must keep, before any process starts (ParameterError naming the
    entry and the rule): unique names, known airframes, controllers and trajectories, a
    vehicle's own values known to its nodes and none of the world's, start positions at
    least ``safety.min_separation_m`` apart. Returns the vehicles' run specs."""
    from fmfc_ros.control.registry import position_controller_names
    from fmfc_ros.model.vehicle import vehicle_file
    source = fleet.source
    seen: dict[str, int] = {}
    for i, v in enumerate(fleet.vehicles):
        if v.name in seen:
            raise _entry_error(source, i, v.name, f'duplicate name (also vehicles[{seen[v.name]}])')
        seen[v.name] = i
        if v.airframe is not None:
            try:
                vehicle_file(v.airframe, 'airframe')
            except ParameterError as exc:
                raise _entry_error(source, i, v.name, str(exc)) from None
        if v.controller is not None and v.controller not in position_controller_names():
            raise _entry_error(source, i, v.name, f'unknown controller {v.controller!r}; accepted: '
                               f'{", ".join(position_controller_names())}')
        if v.trajectory == 'external':
            raise _entry_error(source, i, v.name, 'trajectory external: a fleet flies trajectories '
                               'of config/trajectories.yaml')
        for node, values in v.overrides.items():
            if node not in VEHICLE_EXECUTABLES + ('sim_node',):
                raise _entry_error(source, i, v.name, f'set {node}: accepted nodes: '
                                   f'{", ".join(VEHICLE_EXECUTABLES + ("sim_node",))}')
            world = sorted(k for k in values if node == 'sim_node' and not is_vehicle_sim_parameter(k))
            if world:
                raise _entry_error(source, i, v.name, f'set sim_node {", ".join(world)}: the '
                                   "world's, not a vehicle's (a vehicle may set "
                                   f'{", ".join(p + ("*" if p.endswith((".", "_")) else "") for p in VEHICLE_SIM_PREFIXES)})')
    from fmfc_ros.model.trajectories import trajectory_from_params, trajectory_names
    specs = fleet.run_specs(base)
    starts, durations = [], []
    for i, (v, spec) in enumerate(zip(fleet.vehicles, specs)):
        try:
            params = node_parameters(spec)
            check_rotor_counts(params)
            generator = params['trajectory_generator']
            names = trajectory_names(generator, 'trajectories')
            if v.trajectory is not None and v.trajectory not in names:
                raise ParameterError(f'unknown trajectory {v.trajectory!r}; accepted: '
                                     f'{", ".join(names)}')
            durations.append(trajectory_from_params(generator['trajectory'], generator,
                                                    'trajectory_generator').duration_s)
        except ParameterError as exc:
            raise _entry_error(source, i, v.name, str(exc)) from None
        starts.append(params['sim_node']['initial_position_m'])
    if base.duration_s is None:
        # One world, one duration: the longest of the vehicles' trajectories.
        specs = tuple(dataclasses.replace(s, duration_s=max(durations)) for s in specs)
    from sim_node.separation import SeparationMonitor
    monitor = SeparationMonitor.from_params(node_parameters(specs[0])['sim_node'], source)
    pair = monitor.closest_pair(starts)
    if pair is not None and monitor.min_separation_m > 0 and pair[2] < monitor.min_separation_m:
        i, j, d = pair
        raise _entry_error(source, j, fleet.vehicles[j].name,
                           f'starts {d:.3f} m from vehicles[{i}] ({fleet.vehicles[i].name!r}): '
                           f'start positions must be at least safety.min_separation_m = '
                           f'{monitor.min_separation_m:g} m apart (offset_m)')
    return specs


# -- the graph of a fleet ------------------------------------------------------------------
def fleet_graph(graph: Graph, fleet: Fleet) -> Graph:
    """``graph`` for a fleet: each vehicle node once per vehicle under its namespace
    (labelled ``<vehicle>/<node>``), the world's nodes once in the root namespace."""
    nodes = []
    for node in graph.nodes:
        if node.executable in VEHICLE_EXECUTABLES:
            nodes += [dataclasses.replace(node, namespace=v.name, label=f'{v.name}/{node.name}')
                      for v in fleet.vehicles]
        else:
            nodes.append(dataclasses.replace(node, namespace=''))
    return Graph(graph.path, dict(graph.args), tuple(nodes))


def vehicle_sim_parameters(world: Mapping[str, Any], own: Mapping[str, Any],
                           where: str) -> dict[str, Any]:
    """A vehicle's plant parameters: the simulator's ``world`` values with the vehicle's
    ``own`` (a vehicle file of ``fleet.vehicle_files``) over them; another
    ``vehicle_name`` brings that airframe's ``vehicle.*`` defaults first. Only a vehicle's
    parameters may differ (ParameterError naming ``where`` and the parameter)."""
    from fmfc_ros.graph.node_types import merged_parameters
    world_keys = sorted(k for k in own if not is_vehicle_sim_parameter(k))
    if world_keys:
        raise ParameterError(f'{where}: {", ".join(world_keys)}: the world\'s parameters, the '
                             "simulator's own; a vehicle file holds only a vehicle's")
    out = dict(world)
    name = own.get('vehicle_name', world.get('vehicle_name'))
    if name != world.get('vehicle_name'):
        airframe = merged_parameters('sim_node', '', {'vehicle_name': name})
        out.update({k: v for k, v in airframe.items() if k.startswith('vehicle.')})
    out.update(own)
    return out
