"""Which position and attitude controllers exist: one registry for the nodes, the engine,
the CLI, the tables and the studies.

Controllers are entry points of the groups ``fmfc_ros.position_controllers`` and
``fmfc_ros.attitude_controllers`` (``name = module:Class``): this package registers its
own (``fmfc_ros.control.builtins``), and any installed distribution can add more, which
``controller_type:=<name>`` then selects everywhere (docs/plugins.md). A class is loaded
only when it is first asked for, so a broken plugin fails with a message naming its entry
point and distribution when it is used, and never stops the built-ins from working.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any

from fmfc_ros.control import builtins
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec

POSITION_GROUP = builtins.POSITION_GROUP
ATTITUDE_GROUP = builtins.ATTITUDE_GROUP
_BUILTIN_TABLES = {POSITION_GROUP: builtins.POSITION_CONTROLLERS,
                   ATTITUDE_GROUP: builtins.ATTITUDE_CONTROLLERS}
_KIND = {POSITION_GROUP: 'position controller', ATTITUDE_GROUP: 'attitude controller'}


@dataclass(frozen=True)
class ControllerEntry:
    """One registered controller: where it comes from, loaded on demand."""

    name: str
    target: str            # 'module:Class'
    distribution: str      # the distribution that registered it
    group: str

    @property
    def builtin(self) -> bool:
        return _BUILTIN_TABLES[self.group].get(self.name) == self.target

    def load(self) -> type:
        return _load(self)


@functools.lru_cache(maxsize=None)
def _load(entry: ControllerEntry) -> type:
    module_name, _, attribute = entry.target.partition(':')
    try:
        cls = getattr(import_module(module_name), attribute)
    except Exception as exc:   # noqa: BLE001 - any failure of a plugin's import is reported
        raise ParameterError(f'{_KIND[entry.group]} {entry.name!r} (entry point {entry.target} of '
                             f'{entry.distribution}, group {entry.group}) cannot be loaded: '
                             f'{type(exc).__name__}: {exc}') from exc
    if getattr(cls, 'name', entry.name) != entry.name:
        raise ParameterError(f'{_KIND[entry.group]} {entry.name!r}: {entry.target} declares '
                             f'name {cls.name!r}; the entry point name and the class name must agree')
    return cls


@functools.lru_cache(maxsize=None)
def _entries(group: str) -> dict[str, ControllerEntry]:
    found: dict[str, ControllerEntry] = {}
    for ep in entry_points(group=group):
        dist = ep.dist.name if ep.dist is not None else '(unknown distribution)'
        if ep.name in found and found[ep.name].target != ep.value:
            raise ParameterError(f'{_KIND[group]} {ep.name!r} is registered twice, by '
                                 f'{found[ep.name].distribution} ({found[ep.name].target}) and '
                                 f'{dist} ({ep.value})')
        found[ep.name] = ControllerEntry(ep.name, ep.value, dist, group)
    # A bare source checkout has no metadata: the built-ins are still there.
    for name, target in _BUILTIN_TABLES[group].items():
        found.setdefault(name, ControllerEntry(name, target, 'fmfc_ros', group))
    table = _BUILTIN_TABLES[group]
    ordered = [found[name] for name in table] + sorted(
        (e for e in found.values() if e.name not in table), key=lambda e: e.name)
    return {e.name: e for e in ordered}


def position_controller_names() -> tuple[str, ...]:
    """Built-ins first (in their order), then plugins by name."""
    return tuple(_entries(POSITION_GROUP))


def attitude_controller_names() -> tuple[str, ...]:
    return tuple(_entries(ATTITUDE_GROUP))


def position_controller_class(name: Any, where: str) -> type:
    return _class(POSITION_GROUP, name, where)


def attitude_controller_class(name: Any, where: str) -> type:
    return _class(ATTITUDE_GROUP, name, where)


def paired_attitude_controller(name: Any) -> str | None:
    """The attitude controller the position controller ``name`` is designed over (its
    class's ``paired_attitude_controller``, e.g. lee's own attitude stage), or None: no
    preference, or ``name`` is not registered (whoever builds it reports that)."""
    entry = _entries(POSITION_GROUP).get(name) if isinstance(name, str) else None
    return None if entry is None else getattr(entry.load(), 'paired_attitude_controller', None)


def position_controller_type_spec() -> Spec:
    return Spec('controller_type', 'str', 'position controller (built-ins and plugins)',
                choices=position_controller_names())


def attitude_controller_type_spec() -> Spec:
    return Spec('controller_type', 'str', 'attitude controller (built-ins and plugins)',
                choices=attitude_controller_names())


_CONTROLLER_TYPE = Spec('controller_type', 'str', 'a registered controller\'s name')


def _class(group: str, name: Any, where: str) -> type:
    entries = _entries(group)
    _CONTROLLER_TYPE.check(name, where)    # a string; which names exist is checked below
    if name not in entries:
        raise ParameterError(f'{where}: parameter \'controller_type\' = {name!r} is not a known '
                             f'{_KIND[group]}; valid: {", ".join(entries)}')
    return entries[name].load()


def position_controller_classes() -> dict[str, type]:
    """Every position controller that loads (a broken plugin raises ParameterError)."""
    return {name: entry.load() for name, entry in _entries(POSITION_GROUP).items()}


def attitude_controller_classes() -> dict[str, type]:
    return {name: entry.load() for name, entry in _entries(ATTITUDE_GROUP).items()}


def entries(group: str) -> dict[str, ControllerEntry]:
    """The registered controllers of ``group`` (for ``fmfc controllers`` and the docs)."""
    return dict(_entries(group))


def clear_cache() -> None:
    """Forget what was found (tests that install a plugin at run time)."""
    _entries.cache_clear()
    _load.cache_clear()
