"""The package's node types: the parameters each declares and where their defaults live.

A node owns its declarations: ``NodeType.specs()`` is every parameter the node declares
(name, type, accepted range, unit, description: the ``Spec`` the core validates it with,
declared in the module that reads it; this module only gathers them), and ``NodeType.defaults()`` their default values, read from the package's own parameter
files (``config/*.yaml``, the one home of every gain, vehicle constant and topic name) or,
for a plugin controller, from its ``Spec.default``. A graph file or ``--ros-args`` only
overrides them. The nodes, the in-process engine, ``fmfc params`` and the graph runner
all read this module, which has no ROS in it.

Blocks whose entries the core checks as a whole (``scenarios.*``, ``trajectories.*``) are
declared from what the files and the overrides hold, with inferred types.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

from fmfc_ros.params.files import ParameterError, config_path, load_param_file, node_pattern_matches
from fmfc_ros.params.spec import Spec


def spec_table(*groups: Iterable[Spec], prefix: str = '') -> dict[str, Spec]:
    """Specs by full parameter name."""
    return {prefix + spec.name: spec for group in groups for spec in group}


@dataclass(frozen=True)
class NodeType:
    executable: str
    #: The package's parameter files holding this node's defaults, in order.
    config_files: tuple[str, ...]
    _specs: Callable[[], dict[str, Spec]] = field(repr=False)
    #: Parameters that may change at run time (all others are read-only).
    dynamic: Callable[[], frozenset[str]] = field(default=lambda: frozenset(), repr=False)
    #: Parameter blocks declared from the files and overrides (checked by the core).
    block_prefixes: tuple[str, ...] = ()
    #: The core's reading of every block from a node's parameters (raises ParameterError).
    read_blocks: Callable[[Mapping[str, Any], str], None] = field(
        default=lambda params, where: None, repr=False)
    #: Takes part in the lockstep start handshake (sim_node waits for it before t = 0);
    #: an observer such as the Foxglove bridge does not.
    lockstep_participant: bool = True

    def specs(self) -> dict[str, Spec]:
        return _cached_specs(self.executable)

    def _files(self, fqn: str, vehicle_name: Any) -> list:
        """The default files in order, the vehicle file of ``vehicle_name`` (or of the
        files' own ``vehicle_name``) in ``VEHICLE_FILE``'s place."""
        from fmfc_ros.model.vehicle import vehicle_file
        paths = []
        for name in self.config_files:
            if name != VEHICLE_FILE:
                paths.append(config_path(name))
                continue
            if vehicle_name is None:
                for path in paths:
                    for pattern, values in load_param_file(path).items():
                        if 'vehicle_name' in values and node_pattern_matches(pattern, fqn):
                            vehicle_name = values['vehicle_name']
            paths.append(vehicle_file(vehicle_name, f'{self.executable}: vehicle_name'))
        return paths

    def dynamic_parameters(self) -> frozenset[str]:
        return self.dynamic()

    def in_block(self, name: str) -> bool:
        return any(name.startswith(prefix) for prefix in self.block_prefixes)

    def check_blocks(self, params: Mapping[str, Any], where: str) -> None:
        """Every block in ``params`` (the node's merged parameters) as its core reads it:
        a ParameterError names the first entry refused."""
        self.read_blocks(params, where)

    def defaults(self, namespace: str = '', vehicle_name: Any = None) -> dict[str, Any]:
        """Every declared parameter's default, and the blocks' entries, for a node of this
        type under ``namespace`` (the files' node patterns matched against
        ``/<namespace>/<executable>``, whatever the node is renamed to). ``vehicle_name``
        (default: config/vehicle.yaml's) picks the vehicle file in ``VEHICLE_FILE``'s
        place."""
        ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
        fqn = f'{ns}/{self.executable}'
        specs = self.specs()
        from_files: dict[str, Any] = {}
        for path in self._files(fqn, vehicle_name):
            for pattern, values in load_param_file(path).items():
                if not node_pattern_matches(pattern, fqn):
                    continue
                # Entries for every node (/**) carry what some nodes use; an entry for
                # this node must name only parameters it declares (a typo fails here).
                for_this_node = pattern.rstrip('/').rsplit('/', 1)[-1] == self.executable
                unknown = sorted(n for n in values if n not in specs and not self.in_block(n))
                if for_this_node and unknown:
                    raise ParameterError(f'{path}: {pattern}: {self.executable} has no '
                                         f'parameter(s) {", ".join(unknown)}')
                from_files.update({n: v for n, v in values.items()
                                   if n in specs or self.in_block(n)})
        out: dict[str, Any] = {}
        for name, spec in specs.items():
            if name in from_files:
                out[name] = from_files[name]
            elif spec.default is not None:
                out[name] = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        out.update({n: v for n, v in from_files.items() if self.in_block(n)})
        if vehicle_name is not None and 'vehicle_name' in specs:
            out['vehicle_name'] = vehicle_name
        missing = sorted(set(specs) - set(out))
        if missing:
            raise ParameterError(f'{self.executable}: no default for parameter(s) '
                                 f'{", ".join(missing)} (config/{", config/".join(self.config_files)})')
        return out


#: The place of the vehicle file in a node type's ``config_files``: the file that the
#: node's ``vehicle_name`` names (config/vehicle.yaml, before it, holds the default).
VEHICLE_FILE = 'vehicles/<vehicle_name>.yaml'


# -- the node types --------------------------------------------------------------------
def _vehicle_world() -> dict[str, Spec]:
    from fmfc_ros.model.vehicle import VEHICLE_NAME_SPEC, VEHICLE_SPECS, WORLD_SPECS
    return {**spec_table((VEHICLE_NAME_SPEC,)), **spec_table(VEHICLE_SPECS, prefix='vehicle.'),
            **spec_table(WORLD_SPECS, prefix='world.')}


def _loop_specs() -> dict[str, Spec]:
    from fmfc_ros.model.control_period import CONTROL_RATE_SPEC, STAMP_LEAD_SPEC
    return spec_table((CONTROL_RATE_SPEC, STAMP_LEAD_SPEC))


def _common(odometry: bool = False) -> dict[str, Spec]:
    from fmfc_ros.graph.topics import topic_and_qos_specs
    return spec_table(topic_and_qos_specs(odometry))


def _position_controller_specs() -> dict[str, Spec]:
    from fmfc_ros.control import registry
    from fmfc_ros.control.registry import position_controller_type_spec
    from fmfc_ros.control.position import LIMIT_SPECS
    from fmfc_ros.loops.pairing import INPUT_TIMEOUT_SPEC
    from fmfc_ros.loops.position import POSITION_LOOP_SPECS
    controller_specs: dict[str, Spec] = {}
    for cls in registry.position_controller_classes().values():
        controller_specs.update(spec_table(cls.SPECS))
    return {**_common(odometry=True), **_loop_specs(), **_vehicle_world(),
            **spec_table((position_controller_type_spec(), INPUT_TIMEOUT_SPEC), LIMIT_SPECS,
                         POSITION_LOOP_SPECS),
            **controller_specs}


def _position_dynamic() -> frozenset[str]:
    from fmfc_ros.control.failsafe import FAILSAFE_SPECS
    specs = _cached_specs('position_controller')
    fixed = set(_common(odometry=True)) | set(_loop_specs()) | set(_vehicle_world()) | {'reference_stream', 'wait_for_reference'}
    return frozenset(name for name in specs if name not in fixed) | {s.name for s in FAILSAFE_SPECS}


def _attitude_controller_specs() -> dict[str, Spec]:
    from fmfc_ros.control import registry
    from fmfc_ros.control.registry import attitude_controller_type_spec
    from fmfc_ros.loops.attitude import ATTITUDE_LOOP_SPECS
    from fmfc_ros.loops.pairing import INPUT_TIMEOUT_SPEC
    controller_specs: dict[str, Spec] = {}
    for cls in registry.attitude_controller_classes().values():
        controller_specs.update(spec_table(cls.SPECS))
    return {**_common(odometry=True), **_loop_specs(), **_vehicle_world(),
            **spec_table((attitude_controller_type_spec(), INPUT_TIMEOUT_SPEC), ATTITUDE_LOOP_SPECS),
            **controller_specs}


def _attitude_dynamic() -> frozenset[str]:
    specs = _cached_specs('attitude_controller')
    fixed = set(_common(odometry=True)) | set(_loop_specs()) | set(_vehicle_world())
    return frozenset(name for name in specs if name not in fixed)


def _sim_node_specs() -> dict[str, Spec]:
    from fmfc_ros.model.control_period import CONTROL_RATE_SPEC
    from sim_node.config import SIM_SPECS
    from sim_node.sensors import NOISE_SPECS
    from sim_node.separation import SEPARATION_SPECS
    from sim_node.stepping import FLEET_SPECS, LOCKSTEP_SPECS, RUN_SPECS
    return {**_common(), **_vehicle_world(),
            **spec_table(RUN_SPECS, LOCKSTEP_SPECS, SIM_SPECS, SEPARATION_SPECS, FLEET_SPECS,
                         (CONTROL_RATE_SPEC,)),
            **spec_table(NOISE_SPECS, prefix='odometry_noise.')}


def _trajectory_generator_specs() -> dict[str, Spec]:
    from fmfc_ros.loops.reference import REFERENCE_LOOP_SPECS
    from fmfc_ros.model.control_period import CONTROL_RATE_SPEC
    return {**_common(), **spec_table(REFERENCE_LOOP_SPECS, (CONTROL_RATE_SPEC,))}


def _recorder_specs() -> dict[str, Spec]:
    from fmfc_ros.bag.recording import RECORDER_SPECS
    from fmfc_ros.model.control_period import CONTROL_RATE_SPEC
    return {**_common(odometry=True), **spec_table(RECORDER_SPECS, (CONTROL_RATE_SPEC,))}


def _foxglove_bridge_specs() -> dict[str, Spec]:
    from fmfc_ros.foxglove.rules import BRIDGE_SPECS
    from fmfc_ros.model.control_period import STAMP_LEAD_SPEC
    from fmfc_ros.foxglove.scene import SCENE_SPECS
    from fmfc_ros.model.vehicle import VEHICLE_NAME_SPEC, VEHICLE_SPECS
    return {**_common(), **spec_table(BRIDGE_SPECS, (STAMP_LEAD_SPEC, VEHICLE_NAME_SPEC)),
            **spec_table(SCENE_SPECS, prefix='scene.'), **spec_table(VEHICLE_SPECS, prefix='vehicle.')}


def _read_scenarios(params: Mapping[str, Any], where: str) -> None:
    from sim_node.scenario import scenario_from_params, scenario_names
    for name in scenario_names(params, where):
        scenario_from_params(name, params, where)


def _read_trajectories(params: Mapping[str, Any], where: str) -> None:
    from fmfc_ros.model.trajectories import trajectory_from_params, trajectory_names
    for name in trajectory_names(params, where):
        trajectory_from_params(name, params, where)


NODE_TYPES: dict[str, NodeType] = {t.executable: t for t in (
    NodeType('sim_node', ('topics.yaml', 'vehicle.yaml', VEHICLE_FILE, 'world.yaml', 'loop.yaml',
                          'scenarios.yaml', 'sim.yaml'), _sim_node_specs,
             block_prefixes=('scenarios.',), read_blocks=_read_scenarios),
    NodeType('trajectory_generator', ('topics.yaml', 'loop.yaml', 'trajectories.yaml'),
             _trajectory_generator_specs, lambda: frozenset({'trajectory'}),
             block_prefixes=('trajectories.',), read_blocks=_read_trajectories),
    NodeType('position_controller', ('topics.yaml', 'vehicle.yaml', VEHICLE_FILE, 'world.yaml', 'loop.yaml',
                                     'controllers.yaml'), _position_controller_specs,
             _position_dynamic),
    NodeType('attitude_controller', ('topics.yaml', 'vehicle.yaml', VEHICLE_FILE, 'world.yaml', 'loop.yaml',
                                     'controllers.yaml'), _attitude_controller_specs,
             _attitude_dynamic),
    NodeType('metrics_recorder', ('topics.yaml', 'loop.yaml', 'recorder.yaml'), _recorder_specs),
    NodeType('foxglove_bridge', ('topics.yaml', 'vehicle.yaml', VEHICLE_FILE, 'loop.yaml', 'foxglove.yaml'),
             _foxglove_bridge_specs, lockstep_participant=False),
)}


@functools.lru_cache(maxsize=None)
def _cached_specs(executable: str) -> dict[str, Spec]:
    return NODE_TYPES[executable]._specs()


def node_type(executable: str) -> NodeType:
    if executable not in NODE_TYPES:
        raise ParameterError(f'unknown node {executable!r}; nodes: {", ".join(NODE_TYPES)}')
    return NODE_TYPES[executable]


def merged_parameters(executable: str, namespace: str,
                      *overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A node's defaults with ``overrides`` applied in order (what the node would hold)."""
    vehicle_name = None
    for values in overrides:
        vehicle_name = values.get('vehicle_name', vehicle_name)
    out = node_type(executable).defaults(namespace, vehicle_name)
    for values in overrides:
        out.update(values)
    return out


def clear_cache() -> None:
    """Forget the specs (tests that register a plugin at run time)."""
    _cached_specs.cache_clear()
