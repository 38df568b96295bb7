"""ROS 2 parameter files (``--params-file`` YAML) read without rclpy.

The project keeps every fact (vehicle, gains, scenarios, topics) in ``config/*.yaml`` in
the form ``rcl_yaml_param_parser`` accepts, so the same files feed the nodes (through
``--ros-args --params-file``) and the in-process engine (through this module). Nested
mappings under ``ros__parameters`` become dotted names (``vehicle.mass_kg``), exactly as
rcl flattens them.
"""
from __future__ import annotations

import copy
import functools
import os
import re
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

#: libyaml's parser where PyYAML was built with it (the wheels are), with the same safe
#: constructor and resolver: parsing in pure Python was about a sixth of the launcher's
#: start-up CPU under cProfile (1.65 of 10.5 profiled CPU-s, one run, 2026-12-20).
_SafeLoader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_load_yaml(text: str) -> Any:
    """``yaml.safe_load`` through libyaml when available (same result, same errors)."""
    return yaml.load(text, Loader=_SafeLoader)


class ParameterError(ValueError):
    """A parameter is missing, of the wrong type or out of its accepted range."""


def read_yaml_file(path: Path, what: str, where: str) -> Any:
    """A YAML file's content; ParameterError saying ``cannot read <what> <path>`` or
    ``<where>: malformed YAML``."""
    try:
        return safe_load_yaml(Path(path).read_text())
    except OSError as exc:
        raise ParameterError(f'cannot read {what} {path}: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise ParameterError(f'{where}: malformed YAML: {exc}') from exc


def config_dir() -> Path:
    """Directory holding the package's parameter files.

    Resolution order: ``$FMFC_CONFIG_DIR``; the source checkout this module was imported
    from (``<repo>/config`` beside ``package.xml``); the installed ament share directory
    (``<prefix>/share/fmfc_ros/config``, found through ``ament_index_python`` or, when
    ``AMENT_PREFIX_PATH`` is unset, through this interpreter's prefix).
    """
    env = os.environ.get('FMFC_CONFIG_DIR')
    if env:
        return Path(env)
    return _packaged_config_dir()


@functools.lru_cache(maxsize=1)
def _packaged_config_dir() -> Path:
    """The checkout's or the install's config directory: fixed for the process (looked up
    once: resolving it took a millisecond, and every parameter file asks)."""
    source = Path(__file__).resolve().parents[2]
    if (source / 'package.xml').is_file() and (source / 'config').is_dir():
        return source / 'config'
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('fmfc_ros')) / 'config'
    except Exception:  # noqa: BLE001 - any lookup failure falls through to sys.prefix
        import sys
        return Path(sys.prefix) / 'share' / 'fmfc_ros' / 'config'


def config_path(name: str) -> Path:
    """Path of a packaged parameter file, by file name (``world.yaml``, ``vehicles/hummingbird.yaml``)."""
    path = config_dir() / name
    if not path.is_file():
        raise ParameterError(f'parameter file {name!r} not found in {config_dir()}')
    return path


def _flatten(prefix: str, value: Any, out: dict[str, Any], source: str) -> None:
    if isinstance(value, Mapping):
        for key, sub in value.items():
            if not isinstance(key, str):
                raise ParameterError(f'{source}: parameter name {key!r} under {prefix!r} is not a string')
            _flatten(f'{prefix}.{key}' if prefix else key, sub, out, source)
    else:
        out[prefix] = value


def load_param_file(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Read one parameter file into ``{node pattern: {dotted name: value}}``.

    Raises ParameterError naming the file for unreadable, empty or malformed content.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f'cannot read parameter file {path}: {exc.strerror}') from exc
    # Parsed once per content (an engine run reads about twenty files; parsing them was
    # most of its set-up); each caller gets its own copy to change.
    return copy.deepcopy(_parse_param_text(str(path), text))


@functools.lru_cache(maxsize=256)
def _parse_param_text(path: str, text: str) -> dict[str, dict[str, Any]]:
    try:
        doc = safe_load_yaml(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f'{path}: malformed YAML: {exc}') from exc
    if doc is None:
        raise ParameterError(f'{path}: the parameter file is empty')
    if not isinstance(doc, Mapping):
        raise ParameterError(f'{path}: expected a mapping of node names to ros__parameters')
    result: dict[str, dict[str, Any]] = {}
    for node, body in doc.items():
        if not isinstance(body, Mapping) or 'ros__parameters' not in body:
            raise ParameterError(f'{path}: entry {node!r} has no ros__parameters mapping')
        params = body['ros__parameters'] or {}
        if not isinstance(params, Mapping):
            raise ParameterError(f'{path}: {node!r}.ros__parameters is not a mapping')
        flat: dict[str, Any] = {}
        _flatten('', params, flat, str(path))
        result[str(node)] = flat
    return result


def node_pattern_matches(pattern: str, node_fqn: str) -> bool:
    """rcl's wildcard rules: ``/**`` spans any namespace depth, ``*`` one name token.

    A pattern without a leading slash is a bare node name and matches that name in any
    namespace.
    """
    if not pattern.startswith('/'):
        return node_fqn.rsplit('/', 1)[-1] == pattern
    regex = ''
    for token in pattern.strip('/').split('/'):
        if token == '**':
            regex += '(/[^/]+)*'
        else:
            regex += '/' + '[^/]*'.join(re.escape(part) for part in token.split('*'))
    return re.fullmatch(regex, node_fqn) is not None


def params_for_node(files: Iterable[str | os.PathLike], node_fqn: str) -> dict[str, Any]:
    """Parameters a node with fully qualified name ``node_fqn`` gets from ``files``.

    Later files and later entries override earlier ones, as with repeated
    ``--params-file`` arguments.
    """
    merged: dict[str, Any] = {}
    for path in files:
        for pattern, values in load_param_file(path).items():
            if node_pattern_matches(pattern, node_fqn):
                merged.update(values)
    return merged


def subtree(params: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """Entries under ``prefix.`` with the prefix stripped."""
    dotted = prefix + '.'
    return {k[len(dotted):]: v for k, v in params.items() if k.startswith(dotted)}


__all__ = [
    'ParameterError', 'config_dir', 'config_path', 'load_param_file', 'params_for_node',
    'subtree',
]
