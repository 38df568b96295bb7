"""ROS message classes by type name, and a bag's messages deserialised into them (what the
offline analysis reads; the recorder and the player keep the bytes). Message types and
rclpy's serialisation only: no node, no DDS."""
from __future__ import annotations

import importlib
from typing import Any, Iterator

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.bag.writer import BagError


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` (for deserialising)."""
    package, _, name = type_name.split('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f'message type {type_name} is not installed here') from exc


def decoded(reader: BagReader, topics: set[str] | None = None) -> Iterator[tuple[str, int, Any]]:
    """As ``reader.messages``, deserialised into ROS message objects."""
    from rclpy.serialization import deserialize_message
    types = {t.name: message_class(t.type) for t in reader.topics().values()
             if topics is None or t.name in topics}
    for topic, stamp, data in reader.messages(topics):
        yield topic, stamp, deserialize_message(data, types[topic])
