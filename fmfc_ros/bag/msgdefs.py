"""Complete ``ros2msg`` message definitions, as rosbag2 stores them in MCAP schemas.

rosbag2's encoding (docs/message_definition_encoding.md of ros2/rosbag2): the top-level
``.msg`` text first, then every type it depends on, recursively, each preceded by a line
of 80 ``=`` and a line ``MSG: <package>/msg/<Type>``. The texts are the ``.msg`` files
installed in the ament prefix (``share/<package>/msg/<Type>.msg``), comments included.
"""
from __future__ import annotations

import os
import re
from functools import lru_cache
from pathlib import Path

PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})
DELIMITER = '=' * 80
_FIELD_TYPE = re.compile(r'^([A-Za-z0-9_/]+)')


class MessageDefinitionError(LookupError):
    """A message type whose .msg file cannot be found."""


def _split_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type)."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(f'{type_name!r} is not a message type name (pkg/msg/Type)')


def _share_directories() -> list[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    import sys
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in prefixes]


@lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """The ``.msg`` file of ``type_name`` as installed."""
    package, name = _split_type(type_name)
    for share in _share_directories():
        path = share / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise MessageDefinitionError(f'no .msg file for {type_name} under '
                                 f'{", ".join(map(str, _share_directories()))}')


def dependencies(type_name: str) -> list[str]:
    """Direct non-primitive field types of ``type_name`` as ``pkg/msg/Type``, in order."""
    package, _ = _split_type(type_name)
    out: list[str] = []
    for line in msg_text(type_name).splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        match = _FIELD_TYPE.match(line)
        if match is None:
            continue
        base = match.group(1)
        if base in PRIMITIVES:
            continue  # (constants are always of primitive types)
        if base == 'Header':
            dep = 'std_msgs/msg/Header'
        elif '/' in base:
            dep_package, dep_name = _split_type(base)
            dep = f'{dep_package}/msg/{dep_name}'
        else:
            dep = f'{package}/msg/{base}'
        if dep not in out:
            out.append(dep)
    return out


@lru_cache(maxsize=None)
def full_text(type_name: str) -> str:
    """The top-level definition followed by every dependency, each once."""
    package, name = _split_type(type_name)
    root = f'{package}/msg/{name}'
    seen = [root]
    queue = list(dependencies(root))
    blocks = [msg_text(root).rstrip('\n')]
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.append(dep)
        blocks.append(f'{DELIMITER}\nMSG: {dep}\n{msg_text(dep).rstrip(chr(10))}')
        queue.extend(d for d in dependencies(dep) if d not in seen)
    return '\n'.join(blocks) + '\n'


STAMP_TYPES = frozenset({'Header', 'std_msgs/Header', 'std_msgs/msg/Header',
                         'builtin_interfaces/Time', 'builtin_interfaces/msg/Time'})


def starts_with_stamp(type_name: str) -> bool:
    """True when the first field of ``type_name`` is a std_msgs/Header or a
    builtin_interfaces/Time, so that its CDR starts with the message's stamp (int32 sec,
    uint32 nanosec after the encapsulation): nav_msgs/Odometry, rosgraph_msgs/Clock, ..."""
    for line in msg_text(type_name).splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or re.match(r'\S+\s+\w+\s*=', line):
            continue   # a blank line, a comment or a constant (``uint8 DEBUG=10``)
        match = _FIELD_TYPE.match(line)
        return match is not None and match.group(1) in STAMP_TYPES
    return False
