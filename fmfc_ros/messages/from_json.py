"""ROS 2 messages from JSON objects of their fields (what a Foxglove client publishes in
the ``json`` encoding), checked field by field.

Fields left out keep their defaults; an unknown field, a value of the wrong type or a
list where a message is expected raises ``MessageError`` naming the field's path.
``builtin_interfaces`` Time and Duration also take ROS 1's ``nsec`` for ``nanosec``
(Foxglove writes ROS 1 style times for some schemas).
"""
from __future__ import annotations

import importlib
import json
import math
from typing import Any

from fmfc_ros.messages.wire import MessageError

_INTEGER_TYPES = {'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64',
                  'octet', 'byte', 'char'}
_FLOAT_TYPES = {'float', 'double', 'float32', 'float64', 'long double'}
_RANGES = {'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1), 'octet': (0, 255),
           'byte': (0, 255), 'char': (0, 255), 'int16': (-2 ** 15, 2 ** 15 - 1),
           'uint16': (0, 2 ** 16 - 1), 'int32': (-2 ** 31, 2 ** 31 - 1),
           'uint32': (0, 2 ** 32 - 1), 'int64': (-2 ** 63, 2 ** 63 - 1),
           'uint64': (0, 2 ** 64 - 1)}
_TIME_TYPES = {('builtin_interfaces', 'msg', 'Time'), ('builtin_interfaces', 'msg', 'Duration')}


def message_from_json(msg_type: type, data: bytes | str, what: str = 'message') -> Any:
    """A ``msg_type`` message from JSON text or bytes (an object of its fields)."""
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise MessageError(f'{what}: not valid JSON ({exc})') from None
    return message_from_dict(msg_type, obj, what)


def message_from_dict(msg_type: type, obj: Any, path: str = 'message') -> Any:
    if not isinstance(obj, dict):
        raise MessageError(f'{path}: expected an object of the fields of '
                           f'{_type_name(msg_type)}, got {type(obj).__name__}')
    msg = msg_type()
    fields = msg_type.get_fields_and_field_types()
    slot_types = dict(zip(fields, msg_type.SLOT_TYPES))
    for key, value in obj.items():
        name = key
        if name == 'nsec' and _namespaced(msg_type) in _TIME_TYPES:
            name = 'nanosec'
        if name not in fields:
            raise MessageError(f'{path}.{key}: {_type_name(msg_type)} has no such field')
        setattr(msg, name, _value(slot_types[name], value, f'{path}.{key}'))
    return msg


def _namespaced(msg_type: type) -> tuple[str, ...]:
    module = msg_type.__module__.split('.')
    return (module[0], module[1], msg_type.__name__)


def _type_name(msg_type: type) -> str:
    return '/'.join(_namespaced(msg_type))


def _class_of(namespaced) -> type:
    module = importlib.import_module('.'.join(namespaced.namespaces))
    return getattr(module, namespaced.name)


def _value(slot, value: Any, path: str) -> Any:
    from rosidl_parser.definition import (AbstractNestedType, AbstractString, BasicType,
                                          NamespacedType)
    if isinstance(slot, AbstractNestedType):
        if not isinstance(value, list):
            raise MessageError(f'{path}: expected a list, got {type(value).__name__}')
        items = [_value(slot.value_type, v, f'{path}[{i}]') for i, v in enumerate(value)]
        size = getattr(slot, 'size', None)
        if getattr(slot, 'has_maximum_size', lambda: False)() and len(items) > slot.maximum_size:
            raise MessageError(f'{path}: at most {slot.maximum_size} elements')
        if size is not None and not hasattr(slot, 'maximum_size') and len(items) != size:
            raise MessageError(f'{path}: expected {size} elements, got {len(items)}')
        return items
    if isinstance(slot, NamespacedType):
        return message_from_dict(_class_of(slot), value, path)
    if isinstance(slot, AbstractString):
        if not isinstance(value, str):
            raise MessageError(f'{path}: expected a string, got {value!r}')
        return value
    if isinstance(slot, BasicType):
        kind = slot.typename
        if kind == 'boolean':
            if not isinstance(value, bool):
                raise MessageError(f'{path}: expected a boolean, got {value!r}')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MessageError(f'{path}: expected a number, got {value!r}')
        if kind in _FLOAT_TYPES:
            return float(value)
        if kind in _INTEGER_TYPES:
            if not float(value).is_integer():
                raise MessageError(f'{path}: expected an integer, got {value!r}')
            low, high = _RANGES.get(kind, (-math.inf, math.inf))
            if not low <= value <= high:
                raise MessageError(f'{path}: {value!r} is outside {kind} ({low}..{high})')
            return int(value)
    raise MessageError(f'{path}: unsupported field type {slot!r}')
