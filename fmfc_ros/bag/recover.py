"""``fmfc bag recover``: rebuild an MCAP file's index and the bag's metadata.yaml after
its recorder died without closing it (SIGKILL, power loss).

The file is read record by record from the start; everything up to the last complete
chunk is kept (a chunk cut short is what the crash lost), written again as a complete
MCAP file with summary and index, and metadata.yaml is regenerated from it. The damaged
original is kept beside it as ``<name>.mcap.damaged``.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from fmfc_ros.bag.reader import MCAP_MAGIC, find_mcap
from fmfc_ros.bag.writer import (BagError, BagWriter, TopicInfo, bag_metadata,
                                 write_metadata_yaml)


# What a scan of a file cut short raises: a missing footer (EndOfFile, a McapError), a
# record or chunk cut short (struct.error, a bad length or CRC), a truncated zstd frame.
DAMAGED_TAIL = (McapError, struct.error, EOFError, ValueError, zstandard.ZstdError)


@dataclass(frozen=True)
class RecoveryReport:
    path: Path
    messages: int
    topics: int
    lost_tail: bool
    backup: Path

    def describe(self) -> str:
        tail = ('the file ended without its summary (at most the chunk being written was lost)'
                if self.lost_tail else 'the file was complete')
        return (f'recovered {self.messages} messages on {self.topics} topics into '
                f'{self.path}; {tail}; the original is kept as {self.backup.name}')


def recover(path: str | Path) -> RecoveryReport:
    bag = Path(path)
    source = find_mcap(bag)
    with source.open('rb') as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f'{source} is not an MCAP file')
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[Metadata] = []
    lost_tail = False
    with source.open('rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Metadata) and record.name != 'rosbag2':
                    metadata.append(record)
        except DAMAGED_TAIL:
            lost_tail = True  # no footer, or a record cut short: the crash's tail

    directory = bag if bag.is_dir() else bag.parent
    backup = source.with_suffix('.mcap.damaged')
    source.replace(backup)
    staging = directory / '.recovering'
    writer = BagWriter(staging, library='fmfc_ros recover', file_name=source.name)
    ids = {}
    for channel_id, channel in sorted(channels.items()):
        schema = schemas.get(channel.schema_id)
        qos = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]') or []
        ids[channel_id] = writer.add_topic(TopicInfo(
            channel.topic, schema.name if schema else '', qos,
            channel.metadata.get('topic_type_hash', ''), channel.message_encoding))
    for record in metadata:
        writer.add_metadata(record.name, record.metadata)
    for message in messages:
        if message.channel_id in ids:
            writer.write(ids[message.channel_id], message.log_time, message.data)
    writer.close()
    target = directory / source.name
    writer.file_path.replace(target)
    info = bag_metadata(target.name, list(writer.topics.values()),
                        [writer.counts[c] for c in writer.topics], writer.start_ns, writer.end_ns)
    if bag.is_dir():
        write_metadata_yaml(directory, info)
    for leftover in staging.iterdir():
        leftover.unlink()
    staging.rmdir()
    return RecoveryReport(target, len(messages), len(channels), lost_tail, backup)
