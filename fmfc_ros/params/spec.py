"""Declared parameters: name, type, accepted range, unit and meaning, in one place.

A ``Spec`` validates a value read from a parameter file (core objects) and describes the
same parameter to ROS (``fmfc_ros.runtime.parameters`` turns it into a
``ParameterDescriptor``), so the range a describe-parameters request (what ``ros2 param
describe`` sends; the CLI itself is not on these machines) returns is the one the core
enforces.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from fmfc_ros.params.files import ParameterError

KINDS = ('float', 'int', 'bool', 'str', 'float[]', 'int[]', 'str[]')


@dataclass(frozen=True)
class Spec:
    """One parameter: ``kind`` is a ROS parameter type; ranges are inclusive unless open."""

    name: str
    kind: str
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    default: Any = None
    read_only: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: unknown kind {self.kind!r}')

    # -- description ------------------------------------------------------------------
    def accepted(self) -> str:
        """Human-readable accepted values, e.g. ``a float in (0, inf) kg``."""
        base = {'float': 'a float', 'int': 'an integer', 'bool': 'a boolean',
                'str': 'a string', 'float[]': 'a list of floats',
                'int[]': 'a list of integers', 'str[]': 'a list of strings'}[self.kind]
        if self.length is not None:
            base = base.replace('a list of', f'a list of {self.length}')
        if self.choices is not None:
            base += ' in {' + ', '.join(self.choices) + '}'
        if self.low is not None or self.high is not None:
            lo = '-inf' if self.low is None else _fmt(self.low)
            hi = 'inf' if self.high is None else _fmt(self.high)
            lb = '(' if (self.low is None or self.low_open) else '['
            rb = ')' if (self.high is None or self.high_open) else ']'
            each = ', each' if self.kind.endswith('[]') else ''
            base += f'{each} in {lb}{lo}, {hi}{rb}'
        if self.unit:
            base += f' [{self.unit}]'
        return base

    # -- validation -------------------------------------------------------------------
    def check(self, value: Any, where: str, key: str | None = None) -> Any:
        """Return ``value`` coerced to its kind, or raise ParameterError naming it.

        ``key`` is the full parameter name to report (default: ``name``).
        """
        shown = key or self.name
        try:
            return self._checked(value)
        except _Refused as refused:
            raise ParameterError(f'{where}: parameter {shown!r} = {value!r} {refused}; '
                                 f'accepted: {self.accepted()}') from None

    def refusal(self, value: Any) -> str | None:
        """Why ``value`` is refused (e.g. ``is out of range``), or None if it is accepted:
        ``check``'s reason without its message, for callers that name the value their own
        way (a command-line option)."""
        try:
            self._checked(value)
        except _Refused as refused:
            return str(refused)
        return None

    def _checked(self, value: Any) -> Any:
        fail = _Refused
        if self.kind.endswith('[]'):
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
                raise fail('is not a list')
            if self.length is not None and len(value) != self.length:
                raise fail(f'has {len(value)} entries')
            item_kind = self.kind[:-2]
            items = tuple(self._check_scalar(item_kind, v, fail) for v in value)
            return items
        return self._check_scalar(self.kind, value, fail)

    def _check_scalar(self, kind: str, value: Any, fail) -> Any:
        if kind == 'bool':
            if not isinstance(value, bool):
                raise fail('is not a boolean')
            return value
        if kind == 'str':
            if not isinstance(value, str):
                raise fail('is not a string')
            if self.choices is not None and value not in self.choices:
                raise fail('is not one of the valid values')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail('is not a number' if kind == 'float' else 'is not an integer')
        if kind == 'int':
            if isinstance(value, float):
                raise fail('is not an integer')
            number: float = value
        else:
            try:
                number = float(value)
            except OverflowError:   # an integer beyond any float
                raise fail('is out of range') from None
            if not math.isfinite(number):
                raise fail('is not finite')
        if self.low is not None and (number < self.low or (self.low_open and number == self.low)):
            raise fail('is out of range')
        if self.high is not None and (number > self.high or (self.high_open and number == self.high)):
            raise fail('is out of range')
        return number


class _Refused(Exception):
    """A value a Spec refuses; its text is the reason (``is out of range``)."""


def _fmt(x: float) -> str:
    return f'{x:g}'


def read_params(specs: Iterable[Spec], params: Mapping[str, Any], where: str,
                prefix: str = '', allow_unknown: bool = False) -> dict[str, Any]:
    """Validate ``params[prefix + spec.name]`` for every spec.

    Missing entries take the spec's default when it has one and are an error otherwise;
    entries under ``prefix`` that no spec declares are an error (typos fail loudly)
    unless ``allow_unknown``.
    """
    specs = list(specs)
    out: dict[str, Any] = {}
    for spec in specs:
        key = prefix + spec.name
        if key in params:
            out[spec.name] = spec.check(params[key], where, key)
        elif spec.default is not None:
            out[spec.name] = spec.check(spec.default, where, key)
        else:
            raise ParameterError(f'{where}: missing parameter {key!r}; expected {spec.accepted()}')
    if not allow_unknown:
        known = {prefix + s.name for s in specs}
        unknown = sorted(k for k in params if k.startswith(prefix) and k not in known)
        if unknown:
            raise ParameterError(f'{where}: unknown parameter(s) {", ".join(unknown)}; '
                                 f'known under {prefix or "(top level)"}: '
                                 f'{", ".join(sorted(known))}')
    return out


def inferred_spec(name: str, value: Any) -> Spec:
    """A spec for a parameter the core validates as part of a larger block (a scenario,
    a trajectory): its type from the value, its checks left to the block's reader."""
    if isinstance(value, bool):
        kind = 'bool'
    elif isinstance(value, int):
        kind = 'int'
    elif isinstance(value, float):
        kind = 'float'
    elif isinstance(value, str):
        kind = 'str'
    elif isinstance(value, (list, tuple)) and value:
        if all(isinstance(v, str) for v in value):
            kind = 'str[]'
        elif all(isinstance(v, bool) for v in value):
            raise ParameterError(f'parameter {name!r}: boolean lists are not supported')
        elif all(isinstance(v, int) for v in value):
            kind = 'int[]'
        else:
            kind = 'float[]'
    else:
        raise ParameterError(f'parameter {name!r} = {value!r}: cannot tell its type')
    return Spec(name, kind, 'checked with its block by the core (see config/)')
