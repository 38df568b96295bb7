"""Reading bags: a rosbag2 directory (metadata.yaml + .mcap) or a bare ``.mcap`` file.

Messages come back in file order, which is the order the recorder received them, so an
offline analysis sees exactly the sequence the online recorder saw. Every failure is a
``BagError`` that says what is wrong and what to do: no bag at the path, not an MCAP
file, an incomplete file (a recorder that was killed: ``fmfc bag recover``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from fmfc_ros.bag.writer import BagError

MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class TopicSummary:
    name: str
    type: str
    count: int
    offered_qos_profiles: str
    type_description_hash: str = ''


def find_mcap(path: Path) -> Path:
    if not path.exists():
        raise BagError(f'no bag at {path}')
    if path.is_file():
        return path
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path} holds no .mcap file: not a bag directory')
    if len(files) > 1:
        raise BagError(f'{path} holds several .mcap files ({", ".join(f.name for f in files)}); '
                       'split bags are not supported')
    return files[0]


class BagReader:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.file_path = find_mcap(self.path)
        try:
            with self.file_path.open('rb') as f:
                magic = f.read(len(MCAP_MAGIC))
        except OSError as exc:
            raise BagError(f'cannot read {self.file_path}: {exc.strerror}') from exc
        if magic != MCAP_MAGIC:
            raise BagError(f'{self.file_path} is not an MCAP file')
        self._stream = self.file_path.open('rb')
        try:
            self._reader = make_reader(self._stream)
            self._summary = self._reader.get_summary()
        except (McapError, ValueError, EOFError, OSError) as exc:
            self._stream.close()
            raise BagError(f'{self.file_path} is incomplete or damaged ({exc}); if its recorder '
                           f'was killed, run: fmfc bag recover {self.path}') from exc
        if self._summary is None:
            self._stream.close()
            raise BagError(f'{self.file_path} has no summary (its recorder was killed?); run: '
                           f'fmfc bag recover {self.path}')

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- description ---------------------------------------------------------------------
    def topics(self) -> dict[str, TopicSummary]:
        stats = self._summary.statistics
        counts = stats.channel_message_counts if stats else {}
        out = {}
        for channel_id, channel in self._summary.channels.items():
            schema = self._summary.schemas.get(channel.schema_id)
            out[channel.topic] = TopicSummary(channel.topic, schema.name if schema else '',
                                              counts.get(channel_id, 0),
                                              channel.metadata.get('offered_qos_profiles', ''),
                                              channel.metadata.get('topic_type_hash', ''))
        return out

    @property
    def start_ns(self) -> int:
        s = self._summary.statistics
        return s.message_start_time if s else 0

    @property
    def end_ns(self) -> int:
        s = self._summary.statistics
        return s.message_end_time if s else 0

    @property
    def message_count(self) -> int:
        s = self._summary.statistics
        return s.message_count if s else 0

    def metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP metadata records, by name."""
        out = {}
        for record in self._reader.iter_metadata():
            out[record.name] = dict(record.metadata)
        return out

    def run_configuration(self) -> dict[str, Any]:
        """What fmfc_ros recorded about how the run was made (values JSON-decoded)."""
        records = self.metadata()
        config = {}
        for name, values in records.items():
            if not name.startswith('fmfc_ros/'):
                continue
            decoded = {}
            for key, value in values.items():
                try:
                    decoded[key] = json.loads(value)
                except ValueError:
                    decoded[key] = value
            config[name.removeprefix('fmfc_ros/')] = decoded
        return config

    def publishers(self) -> dict[str, list[dict[str, Any]]]:
        """Every publisher the recorder saw, by topic (node, offered QoS, when it was first
        seen), in the order it saw them; bags of recorders before this record have none."""
        out: dict[str, list[dict[str, Any]]] = {}
        entries = [(int(name.rsplit('/', 1)[1]), values) for name, values in
                   self.run_configuration().items()
                   if name.startswith('publisher/') and name.rsplit('/', 1)[1].isdigit()]
        for _, values in sorted(entries, key=lambda e: e[0]):
            out.setdefault(values['topic'], []).append(values)
        return out

    def rosbag2_metadata(self) -> dict[str, Any] | None:
        path = self.path / 'metadata.yaml' if self.path.is_dir() else None
        if path is None or not path.is_file():
            return None
        return yaml.safe_load(path.read_text())

    # -- messages ------------------------------------------------------------------------
    def messages(self, topics: set[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time ns, CDR bytes) in file order: of every topic (``None``) or of
        the topics in ``topics`` (full names; an empty set gives nothing)."""
        if topics is not None and not topics:
            return
        try:
            for _, channel, message in self._reader.iter_messages(
                    topics=sorted(topics) if topics else None, log_time_order=False):
                yield channel.topic, message.log_time, message.data
        except (McapError, ValueError, EOFError) as exc:
            raise BagError(f'{self.file_path} is damaged ({exc}); run: fmfc bag recover '
                           f'{self.path}') from exc
