"""The layers of docs/architecture.md: no module imports from a layer below it in the
list (the core never reaches up to the ROS shells or the command line)."""
from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

#: Module prefixes by layer, top (most basic) first; a module may import only from its own
#: layer or the ones above it.
LAYERS = [
    ('facts', ['fmfc_ros', 'fmfc_ros.model.samples', 'fmfc_ros.params.spec', 'fmfc_ros.params.files', 'fmfc_ros.model.vehicle',
               'fmfc_ros.model.rotation', 'fmfc_ros.model.reference_queue', 'fmfc_ros.model.trajectories',
               'fmfc_ros.model.metrics', 'fmfc_ros.model.control_period', 'fmfc_ros.model.summary', 'fmfc_ros.runtime.stop',
               'fmfc_ros.runtime.domains', 'fmfc_ros.runtime.shm_ports', 'fmfc_ros.runtime.dds_profile',
               'fmfc_ros.runtime.handshake', 'fmfc_ros.runtime.liveness',
               'fmfc_ros.executables', 'fmfc_ros.reproduction.paper',
               'fmfc_ros.reproduction.progress', 'fmfc_ros.model.provenance', 'fmfc_ros.foxglove.scene', 'fmfc_ros.foxglove.rules']),
    ('storage', ['fmfc_ros.bag.writer', 'fmfc_ros.bag.msgdefs', 'fmfc_ros.bag.reader',
                 'fmfc_ros.bag.recover', 'fmfc_ros.bag']),
    ('control', ['fmfc_ros.control']),
    ('plant', ['sim_node']),
    ('loops and the graph file', ['fmfc_ros.loops', 'fmfc_ros.graph.node_types', 'fmfc_ros.graph.file']),
    ('in-process runs', ['fmfc_ros.engine.flight', 'fmfc_ros.engine.batch', 'fmfc_ros.reproduction.studies',
                         'fmfc_ros.reproduction.tuning', 'fmfc_ros.engine.step_response', 'fmfc_ros.engine.series',
                         'fmfc_ros.reproduction.plots', 'fmfc_ros.engine.kernels']),
    ('messages', ['fmfc_ros.messages.wire', 'fmfc_ros.messages.cdr', 'fmfc_ros.offline.analysis', 'fmfc_ros.offline.replay',
                  'fmfc_ros.messages.from_json']),
    ('ROS shells', ['fmfc_ros.nodes', 'fmfc_ros.runtime.node']),
    ('graph runs', ['fmfc_ros.runtime.launcher', 'fmfc_ros.runtime.graph_run', 'fmfc_ros.reproduction.table',
                    'fmfc_ros.reproduction.report', 'fmfc_ros.graph.parameter_docs', 'fmfc_ros.foxglove.layout']),
    ('command line', ['fmfc_ros.cli', 'fmfc_ros.entry']),
]
ALLOWED: set[tuple[str, str]] = set()


def layer_of(module: str) -> int | None:
    """The layer of the longest listed prefix of ``module``."""
    matches = [(len(prefix), index) for index, (_, prefixes) in enumerate(LAYERS)
               for prefix in prefixes if module == prefix or module.startswith(prefix + '.')]
    return max(matches)[1] if matches else None


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return {name for name in found if name.split('.')[0] in ('fmfc_ros', 'sim_node')}


def modules():
    for package in ('fmfc_ros', 'sim_node'):
        for path in sorted((REPO / package).rglob('*.py')):
            name = '.'.join(path.relative_to(REPO).with_suffix('').parts).removesuffix('.__init__')
            yield name, path


def test_every_module_belongs_to_a_layer():
    assert [name for name, _ in modules() if layer_of(name) is None] == []


def test_no_module_imports_from_a_layer_below_its_own():
    upward = []
    for name, path in modules():
        mine = layer_of(name)
        for imported in imports_of(path):
            theirs = layer_of(imported)
            if theirs is not None and theirs > mine and (name, imported) not in ALLOWED:
                upward.append(f'{name} ({LAYERS[mine][0]}) imports {imported} ({LAYERS[theirs][0]})')
    assert upward == []


def test_the_core_layers_import_no_rclpy():
    core = {index for index, (title, _) in enumerate(LAYERS)
            if title in ('facts', 'control', 'plant', 'loops and the graph file', 'in-process runs')}
    offenders = [name for name, path in modules() if layer_of(name) in core
                 and any(line.strip().startswith(('import rclpy', 'from rclpy'))
                         for line in path.read_text().splitlines())]
    assert offenders == []
