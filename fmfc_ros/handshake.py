"""The lockstep start handshake: before t = 0 the simulator waits until every edge of the
graph can carry a sample, so that nothing published from t = 0 on is lost.

Subscriptions are volatile (any publisher matches them), and a volatile reader gets only
what a writer sends after the writer has matched it. A node seeing a publisher (reader
side of discovery) says nothing about the publisher having matched the node's reader
(writer side, in another process, possibly starved for a second on a busy machine). So
each participant reports, on ``lockstep/ready`` (std_msgs/String, JSON, repeated when it
changes until the run starts):

- ``ready``: a publisher of each of its inputs is discovered (and its own checks hold);
- ``inputs``: how many readers it has on each topic (its own endpoints: exact);
- ``outputs``: for each topic it publishes, whether its writer has matched every reader
  it can see, and which nodes those readers belong to (with their counts).

The simulator starts when every participant is ready and, for every topic, every writer
of it (participants and the simulator itself) has matched the readers every participant
declared. A writer matches only readers it has discovered, so "matched at least as many
as I see, and I see each declared reader" means each declared reader is matched.

No ROS here: the nodes fill in the reports from their graph queries.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Mapping


@dataclass(frozen=True)
class OutputReport:
    matched: bool                            # every visible reader matched
    readers: Mapping[str, int]               # node fqn -> readers of it the writer sees


@dataclass(frozen=True)
class Report:
    node: str
    ready: bool
    inputs: Mapping[str, int] = field(default_factory=dict)       # topic -> own readers
    outputs: Mapping[str, OutputReport] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps({'node': self.node, 'ready': self.ready, 'inputs': dict(self.inputs),
                           'outputs': {t: {'matched': o.matched, 'readers': dict(o.readers)}
                                       for t, o in self.outputs.items()}}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> 'Report':
        """A report; a bare node name (an announcement that carries nothing else) counts
        as ready with no edges to check."""
        try:
            d = json.loads(text)
        except ValueError:
            return cls(text, True)
        if not isinstance(d, dict) or not isinstance(d.get('node'), str):
            return cls(str(text), True)
        outputs = {t: OutputReport(bool(o.get('matched')), {str(k): int(v) for k, v in
                                                           (o.get('readers') or {}).items()})
                   for t, o in (d.get('outputs') or {}).items()}
        return cls(d['node'], bool(d.get('ready')),
                   {str(k): int(v) for k, v in (d.get('inputs') or {}).items()}, outputs)


def output_report(matched_count: int, readers_by_node: Mapping[str, int]) -> OutputReport:
    return OutputReport(matched_count >= sum(readers_by_node.values()), dict(readers_by_node))


def unmatched_edges(reports: Mapping[str, Report]) -> list[str]:
    """What still blocks the start, as 'topic: writer -> reader' lines (empty: go)."""
    blocked = []
    for writer in reports.values():
        for topic, out in writer.outputs.items():
            for reader in reports.values():
                wanted = reader.inputs.get(topic, 0)
                if not wanted:
                    continue
                if not out.matched or out.readers.get(reader.node, 0) < wanted:
                    blocked.append(f'{topic}: {writer.node} -> {reader.node}')
    return sorted(blocked)
