"""Where parameters live (docs/architecture.md, "Where each concept lives"): every Spec is
declared in a module that reads parameters through it, the node types only gather them,
no node reads its own parameter past its core, and every default comes from config/ (no
Spec of the package carries one, no core dataclass has a numeric default but the few
named here with their reason)."""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from fmfc_ros.graph.node_types import NODE_TYPES, node_type
from fmfc_ros.params.spec import Spec

REPO = Path(__file__).resolve().parent.parent
CORE_FOLDERS = ('fmfc_ros/params', 'fmfc_ros/model', 'fmfc_ros/control', 'sim_node',
                'fmfc_ros/loops', 'fmfc_ros/foxglove', 'fmfc_ros/graph', 'fmfc_ros/bag')
#: Numeric dataclass defaults of the core that are not parameters, and why.
NOT_PARAMETERS = {
    'RunSpec.command_delay_s': 'a run option of the engine: no delay unless one is asked for',
    'EventLog.refused': 'a counter, from zero',
    'AttitudeThrustCommand.yaw_rate_rad_s': 'a message field: no yaw-rate command unless sent',
}


def _sources(folders=('fmfc_ros', 'sim_node')):
    for folder in folders:
        yield from sorted((REPO / folder).rglob('*.py'))


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and
            ((isinstance(n.func, ast.Name) and n.func.id == name) or
             (isinstance(n.func, ast.Attribute) and n.func.attr == name))]


def test_every_module_that_declares_specs_reads_parameters_with_them():
    declaring, not_reading = [], []
    for path in _sources():
        tree = ast.parse(path.read_text())
        if not _calls(tree, 'Spec'):
            continue
        declaring.append(path.name)
        if not (_calls(tree, 'read_params') or _calls(tree, 'check')):
            not_reading.append(str(path.relative_to(REPO)))
    assert len(declaring) > 10
    assert not_reading == []


def test_the_node_types_gather_specs_and_declare_none():
    tree = ast.parse((REPO / 'fmfc_ros' / 'graph' / 'node_types.py').read_text())
    assert _calls(tree, 'Spec') == []


NODE_MODULES = {
    'sim_node': 'sim.py', 'trajectory_generator': 'trajectory_generator.py',
    'position_controller': 'position_controller.py', 'attitude_controller': 'attitude_controller.py',
    'metrics_recorder': 'metrics_recorder.py', 'foxglove_bridge': 'foxglove_bridge.py',
}


@pytest.mark.parametrize('executable', sorted(NODE_MODULES))
def test_no_node_reads_its_own_parameters_past_its_core(executable):
    """A node gets its values from the core object that read them with their Specs (one
    check per path), never by indexing its parameter dictionary by a declared name."""
    own = set(node_type(executable).specs())
    sources = [REPO / 'fmfc_ros' / 'nodes' / NODE_MODULES[executable],
               REPO / 'fmfc_ros' / 'nodes' / 'controller.py']
    read = []
    for path in sources[:1 if executable in ('sim_node', 'trajectory_generator', 'metrics_recorder',
                                             'foxglove_bridge') else 2]:
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant)
                    and node.slice.value in own):
                read.append(f'{path.name}:{node.lineno} [{node.slice.value!r}]')
    assert read == []


def _specs_in(value, seen: set[int]):
    if id(value) in seen:
        return
    seen.add(id(value))
    if isinstance(value, Spec):
        yield value
    elif isinstance(value, (tuple, list, set, frozenset)):
        for item in value:
            yield from _specs_in(item, seen)
    elif isinstance(value, dict):
        for item in value.values():
            yield from _specs_in(item, seen)


def test_no_spec_of_the_package_carries_a_default():
    """Defaults live in config/ only (Spec.default is for plugins, which have no file)."""
    with_default, seen = [], set()
    for path in _sources():
        name = '.'.join(path.relative_to(REPO).with_suffix('').parts).removesuffix('.__init__')
        if name.endswith('__main__'):
            continue
        module = importlib.import_module(name)
        for spec in _specs_in(list(vars(module).values()), seen):
            if spec.default is not None:
                with_default.append(f'{name}: {spec.name} = {spec.default!r}')
    for executable in NODE_TYPES:   # the specs built at run time (controller choices)
        for spec in node_type(executable).specs().values():
            if spec.default is not None:
                with_default.append(f'{executable}: {spec.name} = {spec.default!r}')
    assert with_default == []


def _numeric(value: ast.AST) -> bool:
    if isinstance(value, ast.Constant):
        return isinstance(value.value, (int, float)) and not isinstance(value.value, bool)
    if isinstance(value, (ast.Tuple, ast.List)):
        return bool(value.elts) and all(_numeric(e) for e in value.elts)
    return isinstance(value, (ast.UnaryOp, ast.BinOp))


def test_no_core_dataclass_has_a_numeric_default_but_those_that_are_not_parameters():
    found = []
    for path in _sources(CORE_FOLDERS):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ClassDef):
                continue
            for item in node.body:
                if (isinstance(item, ast.AnnAssign) and item.value is not None
                        and isinstance(item.target, ast.Name) and _numeric(item.value)):
                    found.append(f'{node.name}.{item.target.id}')
    assert sorted(set(found) - set(NOT_PARAMETERS)) == []
    assert sorted(set(NOT_PARAMETERS) - set(found)) == []      # no stale entry


def test_a_block_leaves_out_what_its_defaults_hold_and_a_missing_default_is_named():
    """A scenario block without its optional fields takes the defaults block's values;
    without a defaults block, the missing field is named (no default hides in code)."""
    from fmfc_ros.params.files import ParameterError
    from sim_node.scenario import scenario_from_params
    defaults = node_type('sim_node').defaults()
    scenario = scenario_from_params('nominal', defaults, 'test')
    assert (scenario.payload_kg, scenario.inertia_scale, scenario.wind.name) == \
        (defaults['scenarios.defaults.payload_kg'], (1.0, 1.0, 1.0), 'none')
    bare = {k: v for k, v in defaults.items() if not k.startswith('scenarios.defaults.')}
    with pytest.raises(ParameterError, match="missing parameter 'scenarios.nominal.payload_kg'"):
        scenario_from_params('nominal', bare, 'test')
    with pytest.raises(ParameterError, match="names 'defaults'"):
        scenario_from_params('nominal', {**defaults, 'scenarios.names': ['nominal', 'defaults']},
                             'test')
