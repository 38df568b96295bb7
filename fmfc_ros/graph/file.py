"""The node graph file (``config/graph.yaml``): which nodes run, with which parameters.

The file uses the ROS 2 launch YAML format (``launch:`` with ``arg`` and ``node``
entries, ``param`` lists of ``from:`` files and ``name``/``value`` pairs, ``remap``
lists, ``launch-prefix`` commands the node is started under), restricted to what this project needs, so that
``ros2 launch`` on a full ROS 2 install could read the same file; that is untested here
(no ``ros2`` CLI or ``launch`` package on these machines: only this module reads it in
the tests). Substitutions: ``$(var NAME)``,
``$(find-pkg-share fmfc_ros)`` and ``$(env NAME [DEFAULT])``; node entries may carry
``if:`` / ``unless:`` conditions.

One graph file feeds both ``fmfc launch`` (separate processes over DDS) and the
in-process engine, so the two run with the same parameters: each node's own defaults
(``fmfc_ros.graph.node_types``), then the file's values, then the run's.
"""
from __future__ import annotations

import os
import re
import shlex
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import yaml

from fmfc_ros.params.files import (ParameterError, config_dir, config_path, params_for_node,
                               read_yaml_file)

_SUBSTITUTION = re.compile(r'\$\(([a-z-]+)\s*([^)]*)\)')


@dataclass(frozen=True)
class ParamEntry:
    """Either a parameter file (``path``) or one ``name := value``."""

    path: Path | None = None
    name: str | None = None
    value: Any = None


@dataclass(frozen=True)
class NodeLaunch:
    package: str
    executable: str
    name: str
    namespace: str
    params: tuple[ParamEntry, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    #: Command words the executable runs under (``launch-prefix``, e.g. ``chrt --fifo 20``).
    launch_prefix: tuple[str, ...] = ()
    #: A fleet's vehicle node (``<vehicle>/<node>``, ``fmfc_ros.graph.fleet``): names repeat
    #: across namespaces there, so runs key nodes by ``key``.
    label: str = ''

    @property
    def key(self) -> str:
        """The node's key in a run (its params file, its log lines): the label or the name."""
        return self.label or self.name

    @property
    def fqn(self) -> str:
        ns = '/' + self.namespace.strip('/') if self.namespace.strip('/') else ''
        return f'{ns}/{self.name}'

    def parameters(self) -> dict[str, Any]:
        """The parameters this graph entry gives the node (its files and inline values, in
        order): overrides of the node's own defaults."""
        merged: dict[str, Any] = {}
        for entry in self.params:
            if entry.path is not None:
                merged.update(params_for_node([entry.path], self.fqn))
            else:
                merged[entry.name] = entry.value
        return merged

    def run_parameters(self, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """What the node runs with: its own defaults (``fmfc_ros.graph.node_types``), then this
        entry's parameters, then ``extra`` (the run's own values)."""
        from fmfc_ros.graph.node_types import merged_parameters
        return merged_parameters(self.executable, self.namespace, self.parameters(), extra or {})

    def parameter_files(self) -> list[Path]:
        return [e.path for e in self.params if e.path is not None]

    def inline_parameters(self, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The ``name``/``value`` entries of this node, then ``extra``, in order."""
        inline = {e.name: e.value for e in self.params if e.path is None}
        inline.update(extra or {})
        return inline

    def ros_arguments(self, inline_file: Path | None = None) -> list[str]:
        """``--ros-args`` for this node: name, namespace, params files and remaps.

        The inline values must come in a params file keyed by the node's full name
        (``inline_file``, see ``write_inline_parameters``): rcl ranks ``-p`` values like
        ``/**`` entries, below the node-specific entries of the package's files, which is
        also why ``ros2 launch`` writes such a file for a node's inline parameters
        (``launch_ros.actions.Node`` does, by its source; untested here, where there is
        no ``launch`` package).
        """
        args = ['--ros-args', '-r', f'__node:={self.name}']
        if self.namespace.strip('/'):
            args += ['-r', f'__ns:=/{self.namespace.strip("/")}']
        for entry in self.params:
            if entry.path is not None:
                args += ['--params-file', str(entry.path)]
        if inline_file is not None:
            args += ['--params-file', str(inline_file)]
        for source, target in self.remaps:
            args += ['-r', f'{source}:={target}']
        return args

    def write_inline_parameters(self, directory: Path,
                                extra: Mapping[str, Any] | None = None) -> Path:
        """Write this node's inline values as ``<directory>/<key>.params.yaml``."""
        path = directory / f'{self.key}.params.yaml'
        path.parent.mkdir(parents=True, exist_ok=True)
        body = {self.fqn: {'ros__parameters': _nest(self.inline_parameters(extra))}}
        path.write_text(yaml.safe_dump(body, default_flow_style=None, sort_keys=False))
        return path


def _nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted names back to nested mappings (rcl flattens them again)."""
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        parts = name.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


@dataclass(frozen=True)
class Graph:
    path: Path
    args: dict[str, str]
    nodes: tuple[NodeLaunch, ...] = field(default_factory=tuple)

    def node(self, name: str) -> NodeLaunch:
        for node in self.nodes:
            if node.name == name:
                return node
        raise ParameterError(f'{self.path}: no node named {name!r}; nodes: '
                             f'{", ".join(n.name for n in self.nodes)}')

    def only(self, names) -> 'Graph':
        """The graph with only the nodes named ``names`` (one host's share of a graph run
        across hosts: docs/distributed.md): by name (a fleet's: every vehicle's node of
        that name) or by key (``<vehicle>/<node>``: one vehicle's); ParameterError naming
        one it does not run."""
        for name in names:
            if not any(name in (n.name, n.key) for n in self.nodes):
                self.node(name)   # raises, naming the graph's nodes
        return replace(self, nodes=tuple(n for n in self.nodes if n.name in names or n.key in names))

    def node_by_executable(self, executable: str) -> NodeLaunch:
        for node in self.nodes:
            if node.executable == executable:
                return node
        raise ParameterError(f'{self.path}: no node runs executable {executable!r}')


def _substitute(text: Any, args: Mapping[str, str], where: str) -> Any:
    if not isinstance(text, str):
        return text

    def replace(match: re.Match) -> str:
        kind, body = match.group(1), match.group(2).strip()
        if kind == 'var':
            if body not in args:
                raise ParameterError(f'{where}: $(var {body}) is not a declared arg')
            return str(args[body])
        if kind == 'find-pkg-share':
            if body != 'fmfc_ros':
                raise ParameterError(f'{where}: $(find-pkg-share {body}): only fmfc_ros is known')
            return str(config_dir().parent)
        if kind == 'env':
            name, _, default = body.partition(' ')
            value = os.environ.get(name, default or None)
            if value is None:
                raise ParameterError(f'{where}: environment variable {name} is not set')
            return value
        raise ParameterError(f'{where}: unsupported substitution $({kind} ...)')

    result = _SUBSTITUTION.sub(replace, text)
    if result != text and result != '' and _SUBSTITUTION.fullmatch(text):
        # A whole-value substitution keeps YAML typing: "3" -> 3, "true" -> True.
        try:
            return yaml.safe_load(result)
        except yaml.YAMLError:
            return result
    return result


def load_graph(path: str | Path | None = None, args: Mapping[str, Any] | None = None) -> Graph:
    """Read a graph file; ``args`` override the file's ``arg`` defaults."""
    path = Path(path) if path else config_path('graph.yaml')
    doc = read_yaml_file(path, 'graph file', str(path))
    if not isinstance(doc, Mapping) or not isinstance(doc.get('launch'), list):
        raise ParameterError(f'{path}: expected a top-level "launch:" list')
    given = {k: str(v) for k, v in (args or {}).items()}
    resolved: dict[str, str] = {}
    nodes = []
    declared = set()
    for i, entry in enumerate(doc['launch']):
        where = f'{path}: launch[{i}]'
        if not isinstance(entry, Mapping) or len(entry) != 1:
            raise ParameterError(f'{where}: each entry must be one "arg:" or "node:" mapping')
        kind, body = next(iter(entry.items()))
        if kind == 'arg':
            name = body.get('name')
            declared.add(name)
            value = given.get(name, body.get('default'))
            if value is None:
                raise ParameterError(f'{where}: arg {name!r} has no default and was not given')
            resolved[name] = str(_substitute(value, resolved, where))
        elif kind == 'node':
            if _enabled(body, resolved, where):
                nodes.append(_node(body, resolved, where))
        else:
            raise ParameterError(f'{where}: unsupported entry {kind!r} (arg and node are supported)')
    unknown = sorted(set(given) - declared)
    if unknown:
        raise ParameterError(f'{path}: unknown arg(s) {", ".join(unknown)}; declared: '
                             f'{", ".join(sorted(declared))}')
    return Graph(path, resolved, tuple(nodes))


_TRUE = {'true', '1', 'yes', 'on'}
_FALSE = {'false', '0', 'no', 'off', ''}


def _enabled(body: Mapping[str, Any], args: Mapping[str, str], where: str) -> bool:
    """A node entry's ``if`` / ``unless`` condition (launch's boolean strings)."""
    for key, wanted in (('if', True), ('unless', False)):
        if key in body:
            value = str(_substitute(body[key], args, where)).strip().lower()
            if value not in _TRUE | _FALSE:
                raise ParameterError(f'{where}: {key}: {body[key]!r} gives {value!r}, not a boolean')
            if (value in _TRUE) != wanted:
                return False
    return True


def _node(body: Mapping[str, Any], args: Mapping[str, str], where: str) -> NodeLaunch:
    def sub(value):
        return _substitute(value, args, where)

    for key in ('pkg', 'exec', 'name'):
        if key not in body:
            raise ParameterError(f'{where}: node entry needs {key!r}')
    params = []
    for p in body.get('param', []) or []:
        if 'from' in p:
            params.append(ParamEntry(path=Path(sub(p['from']))))
        elif 'name' in p and 'value' in p:
            params.append(ParamEntry(name=sub(p['name']), value=sub(p['value'])))
        else:
            raise ParameterError(f'{where}: a param entry needs "from" or "name" and "value"')
    remaps = tuple((sub(r['from']), sub(r['to'])) for r in body.get('remap', []) or [])
    prefix = str(sub(body.get('launch-prefix', '')) or '')
    try:
        prefix_words = tuple(shlex.split(prefix))
    except ValueError as exc:
        raise ParameterError(f'{where}: launch-prefix {prefix!r}: {exc}') from exc
    return NodeLaunch(sub(body['pkg']), sub(body['exec']), sub(body['name']),
                      sub(body.get('namespace', '')), tuple(params), remaps, prefix_words)
