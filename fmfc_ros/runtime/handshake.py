"""The lockstep start handshake: before t = 0 the simulator waits until every edge of the
graph can carry a sample, so that nothing published from t = 0 on is lost.

Subscriptions are volatile (any publisher matches them), and a volatile reader gets only
what a writer sends after the writer has matched it. A node seeing a publisher (reader
side of discovery) says nothing about the publisher having matched the node's reader
(writer side, in another process, possibly starved for a second on a busy machine). So
each participant reports, on ``lockstep/ready`` (std_msgs/String, JSON, repeated when it
changes until the run starts):

- ``ready``: a publisher of each of its inputs is discovered (and its own checks hold);
- ``waiting_for``: while not ready, what it still waits for (inputs with no publisher
  seen, its own check), which the simulator names if the start times out;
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
    waiting_for: tuple[str, ...] = ()                              # why not ready yet

    def to_json(self) -> str:
        return json.dumps({'node': self.node, 'ready': self.ready, 'inputs': dict(self.inputs),
                           'outputs': {t: {'matched': o.matched, 'readers': dict(o.readers)}
                                       for t, o in self.outputs.items()},
                           'waiting_for': list(self.waiting_for)}, sort_keys=True)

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
        waiting = d.get('waiting_for') or []
        return cls(d['node'], bool(d.get('ready')),
                   {str(k): int(v) for k, v in (d.get('inputs') or {}).items()}, outputs,
                   tuple(str(w) for w in waiting) if isinstance(waiting, list) else (str(waiting),))


def waiting_for(unseen_inputs: list[str], own_check: str | None) -> tuple[str, ...]:
    """What a participant that is not ready waits for, as the simulator names it: each
    input topic with no publisher seen, then its own check (``own_check``: its name, None
    when it holds)."""
    return tuple([f'a publisher of {t}' for t in unseen_inputs] + ([own_check] if own_check else []))


def describe_missing(name: str, report: Report | None, in_graph: bool,
                     publishing: bool | None = None) -> str:
    """One participant the start is still waiting for, for the simulator's time-out
    message: whether it is in the graph and, from its last report, what it waits for
    (``publishing``: whether discovery shows its report's publisher)."""
    where = 'in the graph' if in_graph else 'not in the graph'
    if report is None:
        if not in_graph:
            return f'{name} ({where})'
        seen = ('' if publishing is None else
                '; its report publisher is discovered' if publishing else
                '; no report publisher of it is discovered')
        return f'{name} ({where}, no report received{seen})'
    if report.waiting_for:
        return f'{name} ({where}, waiting for {"; ".join(report.waiting_for)})'
    return f'{name} ({where})'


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
