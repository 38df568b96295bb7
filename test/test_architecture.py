"""The layers of docs/architecture.md, checked against the code.

The document lists every module of ``fmfc_ros/`` and ``sim_node/`` in exactly one layer,
top (most basic) first, each layer with what ROS it may use. This test reads that list
and fails on: a module that is not listed (or listed twice, or listed but missing); an
import that climbs to a later layer (``import``, ``from ... import``,
``importlib.import_module`` / ``__import__`` of a literal name, and a string literal that
names a module of the package, as a table of programs does); ROS in a layer that says
"no" (or more than message types in a "messages" layer), directly or through what it
imports; a circle between modules or between folders; a participant created or a signal
handler installed outside ``fmfc_ros/runtime/``; an import by a computed name that is not
in ``DYNAMIC_IMPORTS``. ``test_the_checker_catches_*`` feed it bad modules, so that each
rule is shown to fail.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ('fmfc_ros', 'sim_node')
LEVELS = {'no': 0, 'messages': 1, 'rclpy': 2}

#: Imports by a computed name, and why (the checker cannot tell what they load).
DYNAMIC_IMPORTS = {
    'fmfc_ros.control.registry': 'plugin controllers, named by their entry points',
    'fmfc_ros.messages.types': 'message classes, named by a topic\'s type',
    'fmfc_ros.messages.from_json': 'message classes, named by a client\'s schema',
    'fmfc_ros.runtime.process': 'the module a console script runs, named by fmfc_ros.entry',
    'fmfc_ros.runtime.fork': 'the modules of the programs a launcher forks, named by its caller',
    'fmfc_ros.engine.precompile': 'the modules holding numba kernels, listed there',
}
#: Calls that create a DDS participant or install a signal handler: the runtime's alone.
RUNTIME_ONLY_CALLS = {'rclpy.init', 'rclpy.create_node', 'signal.signal',
                      'signal.pthread_sigmask', 'faulthandler.register'}


@dataclass
class Layer:
    number: int
    name: str
    ros: str
    modules: list[str] = field(default_factory=list)


@dataclass
class ModuleFacts:
    """What one module's source shows."""

    imports: set[str] = field(default_factory=set)       # modules of the package
    ros_level: int = 0                                   # from its own third-party imports
    ros_imports: set[str] = field(default_factory=set)
    dynamic_imports: list[int] = field(default_factory=list)   # line numbers
    runtime_calls: list[str] = field(default_factory=list)


# -- reading the document and the sources ------------------------------------------------
LAYER_HEADING = re.compile(r'^### (\d+)\. (\S+) — ')
ROS_LINE = re.compile(r'^ROS: (\w+)\.')
MODULE_LINE = re.compile(r'^- `((?:fmfc_ros|sim_node)/[\w/]*\.py)`')


def parse_layers(text: str) -> list[Layer]:
    """The layers of the document's "Layers" section, in order."""
    layers: list[Layer] = []
    for line in text.splitlines():
        if (m := LAYER_HEADING.match(line)):
            layers.append(Layer(int(m.group(1)), m.group(2), ''))
        elif layers and (m := ROS_LINE.match(line)) and not layers[-1].ros:
            layers[-1].ros = m.group(1)
        elif layers and (m := MODULE_LINE.match(line)):
            layers[-1].modules.append(module_name(m.group(1)))
    return layers


def module_name(path: str) -> str:
    return '.'.join(Path(path).with_suffix('').parts).removesuffix('.__init__')


def repository_sources() -> dict[str, str]:
    out = {}
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob('*.py')):
            out[module_name(str(path.relative_to(REPO)))] = path.read_text()
    return out


def ros_level_of(module: str) -> int:
    """What using third-party ``module`` means: 2 rclpy, 1 message types, 0 not ROS."""
    top = module.split('.')[0]
    if top == 'rclpy':
        return 1 if module == 'rclpy.serialization' else 2
    if top.endswith(('_msgs', '_interfaces')) or top in ('rosidl_runtime_py', 'rosbag2_py'):
        return 1
    return 0


def _resolve(name: str, modules: set[str]) -> str | None:
    """The package module ``name`` refers to (itself, or its longest module prefix)."""
    parts = name.split('.')
    for end in range(len(parts), 0, -1):
        candidate = '.'.join(parts[:end])
        if candidate in modules:
            return candidate
    return None


def _docstring_nodes(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _call_name(func: ast.AST) -> str:
    parts = []
    while isinstance(func, ast.Attribute):
        parts.append(func.attr)
        func = func.value
    if isinstance(func, ast.Name):
        parts.append(func.id)
    return '.'.join(reversed(parts))


def analyse(name: str, source: str, modules: set[str]) -> ModuleFacts:
    facts = ModuleFacts()
    tree = ast.parse(source)
    package = name if source and name in modules and _is_package(name, modules) else \
        name.rpartition('.')[0]
    docstrings = _docstring_nodes(tree)

    def found(imported: str) -> None:
        target = _resolve(imported, modules)
        if target is not None and target != name:
            facts.imports.add(target)
        elif imported.split('.')[0] not in PACKAGES:
            level = ros_level_of(imported)
            if level:
                facts.ros_imports.add(imported)
                facts.ros_level = max(facts.ros_level, level)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')[:len(package.split('.')) - node.level + 1]
                base = '.'.join(anchor + ([base] if base else []))
            for alias in node.names:
                found(f'{base}.{alias.name}' if _resolve(f'{base}.{alias.name}', modules) ==
                      f'{base}.{alias.name}' else base)
        elif isinstance(node, ast.Call):
            called = _call_name(node.func)
            if called in ('importlib.import_module', 'import_module', '__import__'):
                arg = node.args[0] if node.args else None
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found(arg.value)
                else:
                    facts.dynamic_imports.append(node.lineno)
            if called in RUNTIME_ONLY_CALLS:
                facts.runtime_calls.append(f'{called} (line {node.lineno})')
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in docstrings and node.value in modules and node.value != name):
            facts.imports.add(node.value)       # a module named by a string (a program table)
    return facts


def _is_package(name: str, modules: set[str]) -> bool:
    return any(m.startswith(name + '.') for m in modules)


def folder_of(module: str, modules: set[str]) -> str:
    """The folder a module lives in: its package (a root module is a unit of its own)."""
    if _is_package(module, modules) and '.' in module:
        return module
    parent = module.rpartition('.')[0]
    return module if parent in PACKAGES or not parent else parent


# -- the rules ------------------------------------------------------------------------------
def listing_problems(layers: list[Layer], sources: dict[str, str]) -> list[str]:
    listed = [m for layer in layers for m in layer.modules]
    problems = [f'{m} is not listed in any layer' for m in sorted(set(sources) - set(listed))]
    problems += [f'{m} is listed but does not exist' for m in sorted(set(listed) - set(sources))]
    problems += [f'{m} is listed {listed.count(m)} times' for m in sorted(set(listed))
                 if listed.count(m) > 1]
    problems += [f'layer {layer.name} says ROS: {layer.ros!r}' for layer in layers
                 if layer.ros not in LEVELS]
    return problems


def import_problems(layers: list[Layer], sources: dict[str, str]) -> list[str]:
    """Climbing imports, ROS beyond a layer's level, unlisted computed imports, runtime-only
    calls elsewhere."""
    modules = set(sources)
    layer_of = {m: i for i, layer in enumerate(layers) for m in layer.modules}
    facts = {name: analyse(name, text, modules) for name, text in sources.items()}
    problems = []
    for name, f in sorted(facts.items()):
        if name not in layer_of:
            continue
        mine = layers[layer_of[name]]
        for imported in sorted(f.imports):
            theirs = layer_of.get(imported)
            if theirs is not None and theirs > layer_of[name]:
                problems.append(f'{name} ({mine.name}) imports {imported} ({layers[theirs].name}), '
                                'a later layer')
        level = max([f.ros_level] + [LEVELS.get(layers[layer_of[i]].ros, 2) for i in f.imports
                                     if i in layer_of])
        if level > LEVELS.get(mine.ros, 2):
            through = sorted(f.ros_imports) + sorted(i for i in f.imports if i in layer_of and
                                                     LEVELS.get(layers[layer_of[i]].ros, 2) > LEVELS.get(mine.ros, 2))
            problems.append(f'{name} ({mine.name}, ROS: {mine.ros}) uses more ROS through '
                            f'{", ".join(through)}')
        if f.dynamic_imports and name not in DYNAMIC_IMPORTS:
            problems.append(f'{name} imports by a computed name (line '
                            f'{", ".join(map(str, f.dynamic_imports))}); list it in DYNAMIC_IMPORTS')
        if f.runtime_calls and not name.startswith('fmfc_ros.runtime.'):
            problems.append(f'{name} calls {", ".join(f.runtime_calls)}: only fmfc_ros/runtime/ '
                            'creates participants and installs signal handlers')
    return problems


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected parts of more than one node (Tarjan), and self-loops."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1 or v in graph.get(v, ()):
                out.append(sorted(part))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def circle_problems(sources: dict[str, str]) -> list[str]:
    modules = set(sources)
    imports = {name: analyse(name, text, modules).imports for name, text in sources.items()}
    problems = [f'modules import each other in a circle: {" -> ".join(part)}'
                for part in cycles(imports)]
    folders: dict[str, set[str]] = {}
    for name, targets in imports.items():
        mine = folder_of(name, modules)
        folders.setdefault(mine, set()).update(
            folder_of(t, modules) for t in targets if folder_of(t, modules) != mine)
    problems += [f'folders import each other in a circle: {" -> ".join(part)}'
                 for part in cycles(folders)]
    return problems


# -- the package as it is ----------------------------------------------------------------
def _repository():
    return parse_layers((REPO / 'docs' / 'architecture.md').read_text()), repository_sources()


def test_every_module_is_listed_in_exactly_one_layer():
    layers, sources = _repository()
    assert len(layers) >= 10 and [layer.number for layer in layers] == list(range(1, len(layers) + 1))
    assert listing_problems(layers, sources) == []


def test_no_import_climbs_no_layer_uses_more_ros_than_it_says():
    assert import_problems(*_repository()) == []


def test_no_modules_and_no_folders_import_in_a_circle():
    assert circle_problems(repository_sources()) == []


def test_every_computed_import_is_still_there():
    """An entry of DYNAMIC_IMPORTS whose module no longer imports by a computed name is
    stale (so the list cannot grow into a blanket exception)."""
    sources = repository_sources()
    modules = set(sources)
    stale = [m for m in DYNAMIC_IMPORTS
             if m not in sources or not analyse(m, sources[m], modules).dynamic_imports]
    assert stale == []


# -- the checker, fed bad modules -----------------------------------------------------------
DOCUMENT = '''
### 1. base — the base
ROS: no.
- `fmfc_ros/__init__.py` — the package
- `fmfc_ros/base/__init__.py` — folder
- `fmfc_ros/base/facts.py` — facts
### 2. wire — messages
ROS: messages.
- `fmfc_ros/wire/__init__.py` — folder
- `fmfc_ros/wire/codec.py` — codec
### 3. shell — nodes
ROS: rclpy.
- `fmfc_ros/shell/__init__.py` — folder
- `fmfc_ros/shell/node.py` — a node
'''
GOOD = {
    'fmfc_ros': '', 'fmfc_ros.base': '', 'fmfc_ros.wire': '', 'fmfc_ros.shell': '',
    'fmfc_ros.base.facts': 'import math\n',
    'fmfc_ros.wire.codec': 'from nav_msgs.msg import Odometry\nfrom fmfc_ros.base import facts\n',
    'fmfc_ros.shell.node': 'import rclpy\nfrom fmfc_ros.wire.codec import x\n',
}


def _check(changes: dict[str, str], document: str = DOCUMENT) -> list[str]:
    sources = {**GOOD, **changes}
    layers = parse_layers(document)
    return (listing_problems(layers, sources) + import_problems(layers, sources)
            + circle_problems(sources))


def test_the_checker_passes_the_good_modules():
    assert _check({}) == []


def test_the_checker_catches_an_unlisted_module():
    assert _check({'fmfc_ros.base.extra': ''}) == ['fmfc_ros.base.extra is not listed in any layer']


def test_the_checker_catches_climbing_imports_of_every_kind():
    for source in ('from fmfc_ros.shell.node import x\n',
                   'import fmfc_ros.shell.node\n',
                   'def f():\n    from fmfc_ros.shell import node\n',
                   'import importlib\nimportlib.import_module("fmfc_ros.shell.node")\n',
                   '__import__("fmfc_ros.shell.node")\n',
                   'PROGRAMS = {"node": "fmfc_ros.shell.node"}\n'):
        problems = _check({'fmfc_ros.base.facts': source})
        assert any('imports fmfc_ros.shell.node (shell), a later layer' in p for p in problems), source


def test_the_checker_does_not_count_a_docstring_naming_a_module():
    assert _check({'fmfc_ros.base.facts': '"""See fmfc_ros.shell.node."""\n'}) == []


def test_the_checker_catches_ros_in_a_layer_that_says_no():
    for source in ('import rclpy\n', 'def f():\n    from rclpy.serialization import x\n',
                   'from std_msgs.msg import String\n', 'from fmfc_ros.wire import codec\n'):
        problems = _check({'fmfc_ros.base.facts': source})
        assert any('(base, ROS: no) uses more ROS' in p for p in problems), source
    problems = _check({'fmfc_ros.wire.codec': 'from rclpy.node import Node\n'})
    assert any('(wire, ROS: messages) uses more ROS through rclpy.node' in p for p in problems)
    assert _check({'fmfc_ros.wire.codec': 'from rclpy.serialization import serialize_message\n'}) == []


def test_the_checker_catches_circles_between_modules_and_between_folders():
    problems = _check({'fmfc_ros.shell.node': 'from fmfc_ros.shell import other\n',
                       'fmfc_ros.shell.other': 'from fmfc_ros.shell import node\n'},
                      DOCUMENT + '- `fmfc_ros/shell/other.py` — other\n')
    assert 'modules import each other in a circle: fmfc_ros.shell.node -> fmfc_ros.shell.other' \
        in problems
    document = DOCUMENT.replace('- `fmfc_ros/base/facts.py` — facts\n',
                                '- `fmfc_ros/base/facts.py` — facts\n- `fmfc_ros/base/late.py` — x\n')
    problems = _check({'fmfc_ros.base.late': 'def f():\n    from fmfc_ros.wire import codec\n'},
                      document)
    assert 'folders import each other in a circle: fmfc_ros.base -> fmfc_ros.wire' in problems


def test_the_checker_catches_participants_and_signal_handlers_outside_the_runtime():
    problems = _check({'fmfc_ros.shell.node': 'import rclpy\nrclpy.init()\n'})
    assert problems == ['fmfc_ros.shell.node calls rclpy.init (line 2): only fmfc_ros/runtime/ '
                        'creates participants and installs signal handlers']
    problems = _check({'fmfc_ros.shell.node': 'import signal\nsignal.signal(2, None)\n'})
    assert len(problems) == 1 and 'signal.signal' in problems[0]


def test_the_checker_catches_an_unlisted_computed_import():
    problems = _check({'fmfc_ros.base.facts': 'import importlib\nname = "x"\n'
                                              'importlib.import_module(name)\n'})
    assert problems == ['fmfc_ros.base.facts imports by a computed name (line 3); list it in '
                        'DYNAMIC_IMPORTS']
