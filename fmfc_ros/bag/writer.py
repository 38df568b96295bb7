"""Writing rosbag2-compatible bags: a directory with ``metadata.yaml`` and one ``.mcap``.

What makes them readable by the rosbags library (tested) and, untested here, by
``ros2 bag`` (not on these machines), Foxglove and PlotJuggler:

- the MCAP header profile ``ros2``; per topic a schema of encoding ``ros2msg`` holding the
  complete definition (``fmfc_ros.bag.msgdefs``) and a channel of message encoding
  ``cdr`` whose metadata carries ``offered_qos_profiles`` (a YAML string) and the type
  hash, as rosbag2's MCAP plugin writes them;
- the messages are the exact CDR bytes received;
- ``metadata.yaml`` (rosbag2 format version 9: storage ``mcap``, topics with types,
  serialization format, offered QoS as a list, counts, start time, duration), the same
  QoS as the channels (the rosbags reader matches them), and a ``rosbag2`` metadata
  record in the MCAP file with that YAML, as rosbag2 adds on close.

No ROS here: the recorder node hands in bytes and topic descriptions.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml
from mcap.writer import CompressionType, Writer

from fmfc_ros.bag.msgdefs import full_text

ROSBAG2_VERSION = 9
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}


class BagError(RuntimeError):
    """A bag that cannot be written or read; the message says why and what to do."""


@dataclass
class TopicInfo:
    name: str
    type: str                                        # e.g. nav_msgs/msg/Odometry
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ''
    serialization_format: str = 'cdr'

    def qos_yaml(self) -> str:
        return yaml.safe_dump(self.offered_qos_profiles, default_flow_style=False,
                              sort_keys=False) if self.offered_qos_profiles else ''


def bag_file_name(directory: Path) -> str:
    return f'{directory.name}_0.mcap'


class BagWriter:
    """One bag directory; ``close()`` completes the MCAP file and writes metadata.yaml."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False,
                 chunk_size_bytes: int = 1 << 20, compression: str = 'zstd',
                 library: str = 'fmfc_ros', file_name: str | None = None) -> None:
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagError(f'unknown compression {compression!r}; valid: {", ".join(COMPRESSIONS)}')
        if self.path.exists():
            if not overwrite:
                raise BagError(f'bag {self.path} exists; it is never overwritten unless asked '
                               '(bag_overwrite / --force)')
            if not self.path.is_dir() or not ((self.path / 'metadata.yaml').exists()
                                              or any(self.path.glob('*.mcap'))):
                raise BagError(f'{self.path} exists and is not a bag directory; not overwriting it')
            shutil.rmtree(self.path)
        try:
            self.path.mkdir(parents=True)
            self.file_path = self.path / (file_name or bag_file_name(self.path))
            self._stream = open(self.file_path, 'wb')  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f'cannot create bag {self.path}: {exc.strerror or exc}') from exc
        self.topics: dict[int, TopicInfo] = {}
        self.counts: dict[int, int] = {}
        self._schemas: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.failed: str | None = None
        self.closed = False
        self._writer = Writer(self._stream, chunk_size=chunk_size_bytes,
                              compression=COMPRESSIONS[compression])
        self._guard(lambda: self._writer.start(profile='ros2', library=library))

    def _guard(self, action):
        """Run a write; turn an OSError (disk full, I/O error) into a BagError, once."""
        if self.failed:
            raise BagError(self.failed)
        try:
            return action()
        except OSError as exc:
            self.failed = (f'writing bag {self.file_path} failed: {exc.strerror or exc}; the bag '
                           'holds what was flushed before (fmfc bag recover restores it)')
            raise BagError(self.failed) from exc

    def add_topic(self, info: TopicInfo) -> int:
        """Register a topic (schema + channel); returns its channel id."""
        if info.type not in self._schemas:
            text = full_text(info.type)
            self._schemas[info.type] = self._guard(lambda: self._writer.register_schema(
                name=info.type, encoding='ros2msg', data=text.encode()))
        metadata = {'offered_qos_profiles': info.qos_yaml()}
        if info.type_description_hash:
            metadata['topic_type_hash'] = info.type_description_hash
        channel = self._guard(lambda: self._writer.register_channel(
            topic=info.name, message_encoding=info.serialization_format,
            schema_id=self._schemas[info.type], metadata=metadata))
        self.topics[channel] = info
        self.counts[channel] = 0
        return channel

    def write(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        sequence = self.counts[channel_id]
        self._guard(lambda: self._writer.add_message(
            channel_id=channel_id, log_time=log_time_ns, data=data, publish_time=log_time_ns,
            sequence=sequence))
        self.counts[channel_id] = sequence + 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def add_metadata(self, name: str, values: Mapping[str, Any]) -> None:
        """An MCAP metadata record (string values; others are written as JSON)."""
        import json
        data = {k: v if isinstance(v, str) else json.dumps(v) for k, v in values.items()}
        self._guard(lambda: self._writer.add_metadata(name, data))

    def flush(self) -> None:
        """End the current chunk and hand the file to the OS: it survives a SIGKILL."""
        self._guard(self._writer.flush)

    def metadata(self) -> dict[str, Any]:
        """The rosbag2 metadata of what was written so far."""
        return bag_metadata(self.file_path.name, list(self.topics.values()),
                            [self.counts[c] for c in self.topics], self.start_ns, self.end_ns)

    def close(self) -> dict[str, Any]:
        """Finish the MCAP file (index, summary) and write metadata.yaml."""
        if self.closed:
            return self.metadata()
        self.closed = True
        info = self.metadata()
        try:
            if not self.failed:
                self._writer.add_metadata('rosbag2', {
                    'serialized_metadata': yaml.safe_dump(info['rosbag2_bagfile_information'],
                                                          sort_keys=False),
                    'ros_distro': 'jazzy'})
                self._writer.finish()
        except OSError as exc:
            self.failed = f'finishing bag {self.file_path} failed: {exc.strerror or exc}'
        finally:
            try:
                self._stream.close()
            except OSError:
                pass
        write_metadata_yaml(self.path, info)
        if self.failed:
            raise BagError(self.failed)
        return info


def bag_metadata(file_name: str, topics: list[TopicInfo], counts: list[int],
                 start_ns: int | None, end_ns: int | None) -> dict[str, Any]:
    start = start_ns or 0
    duration = max(0, (end_ns or start) - start)
    total = sum(counts)
    return {'rosbag2_bagfile_information': {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': t.offered_qos_profiles,
                                'type_description_hash': t.type_description_hash},
             'message_count': n}
            for t, n in zip(topics, counts)],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': None,
        'ros_distro': 'jazzy',
    }}


def write_metadata_yaml(directory: Path, info: Mapping[str, Any]) -> Path:
    path = directory / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump(dict(info), sort_keys=False))
    tmp.replace(path)
    return path


def qos_dict(history: str, depth: int, reliability: str, durability: str,
             deadline_ns: int, lifespan_ns: int, liveliness: str, lease_ns: int,
             avoid_ros_namespace_conventions: bool) -> dict[str, Any]:
    """A QoS profile as rosbag2 (v9) writes it: names in lower case, times as sec/nsec."""
    def t(ns: int) -> dict[str, int]:
        return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': t(deadline_ns), 'lifespan': t(lifespan_ns),
            'liveliness': liveliness, 'liveliness_lease_duration': t(lease_ns),
            'avoid_ros_namespace_conventions': avoid_ros_namespace_conventions}
