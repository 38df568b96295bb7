"""What the metrics recorder records and how (its parameters, checked): the bag's path,
compression, chunking and flushing, which topics (``record_include`` / ``record_exclude``
regular expressions on full names), which must be subscribed before it reports ready,
and where the metrics summary goes. No ROS here."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from fmfc_ros.bag.writer import COMPRESSIONS
from fmfc_ros.params.patterns import TopicFilter
from fmfc_ros.params.spec import Spec, read_params

RECORDER_SPECS = (
    Spec('summary_path', 'str', 'JSON summary written at shutdown (\'\' for none)'),
    Spec('reference_stream', 'bool', 'a trajectory generator is part of the graph: wait for '
         'the reference of every stamp'),
    Spec('publish_period_s', 'float', 'sim time between metrics messages', 's',
         low=0.0, low_open=True, high=3600.0),
    Spec('bag_path', 'str', 'bag directory to write (\'\' records none)'),
    Spec('bag_overwrite', 'bool', 'replace an existing bag at bag_path'),
    Spec('bag_compression', 'str', 'chunk compression', choices=tuple(COMPRESSIONS)),
    Spec('bag_chunk_size_bytes', 'int', 'uncompressed size at which a chunk is closed', 'B',
         low=1024, high=1 << 30),
    Spec('bag_flush_interval_s', 'float', 'wall time between flushes to the file (what a '
         'SIGKILL can lose at most)', 's', low=0.0, low_open=True, high=3600.0),
    Spec('record_include', 'str[]', 'regular expressions: full topic names to record'),
    Spec('record_exclude', 'str[]', 'regular expressions: full topic names never recorded'),
    Spec('record_wait_for', 'str[]', 'topics (keys of topics.*, or /clock) that must be '
         'subscribed before this node reports ready'),
    Spec('record_depth', 'int', 'history depth of the recording subscriptions', '',
         low=1, high=1_000_000),
    Spec('run_config_path', 'str', 'JSON description of the run to store in the bag '
         '(\'\' for none)'),
    Spec('fleet.vehicles', 'str[]', 'a fleet: the vehicles whose metrics this node computes, '
         'each from its own topics under /<name>/ (empty: one vehicle, this node\'s namespace)'),
)


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder's parameters (``RECORDER_SPECS``), checked."""

    summary_path: str
    reference_stream: bool
    publish_period_s: float
    bag_path: str
    bag_overwrite: bool
    bag_compression: str
    bag_chunk_size_bytes: int
    bag_flush_interval_s: float
    recorded: TopicFilter
    record_wait_for: tuple[str, ...]
    record_depth: int
    run_config_path: str
    #: A fleet's vehicles (``fleet.vehicles``); empty: one vehicle, the node's namespace.
    vehicles: tuple[str, ...] = ()

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'RecorderSettings':
        v = read_params(RECORDER_SPECS, params, where, allow_unknown=True)
        recorded = TopicFilter(v['record_include'], v['record_exclude'],
                               'record_include', 'record_exclude')
        return cls(v['summary_path'], v['reference_stream'], v['publish_period_s'],
                   v['bag_path'], v['bag_overwrite'], v['bag_compression'],
                   v['bag_chunk_size_bytes'], v['bag_flush_interval_s'], recorded,
                   tuple(v['record_wait_for']), v['record_depth'], v['run_config_path'],
                   tuple(v['fleet.vehicles']))

    def wait_for(self) -> list[str]:
        """``record_wait_for`` (without ``trajectory`` when no generator streams it: the
        references then come when a user sends them)."""
        return [k for k in self.record_wait_for if self.reference_stream or k != 'trajectory']


class RecentMessages:
    """A topic recorded through several subscriptions (one added for a publisher the first
    could not match) gets the messages of a publisher they all match once per
    subscription: the first copy is the message, a copy of the same bytes from another
    subscription is a duplicate, and the same bytes again from a subscription that
    delivered them already are a new message (a publisher may repeat itself). The last
    ``size`` messages are remembered, with the subscriptions that delivered each."""

    def __init__(self, size: int = 4096) -> None:
        from collections import OrderedDict
        self._size = size
        self._delivered: 'OrderedDict[bytes, set[int]]' = OrderedDict()

    def first(self, data: bytes, subscription: int) -> bool:
        """Whether ``data`` from ``subscription`` is a message (True) or another
        subscription's copy of one (False)."""
        delivered = self._delivered.get(data)
        if delivered is not None and subscription not in delivered:
            delivered.add(subscription)
            return False
        self._delivered[data] = {subscription}
        self._delivered.move_to_end(data)
        if len(self._delivered) > self._size:
            self._delivered.popitem(last=False)
        return True
