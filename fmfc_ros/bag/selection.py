"""What ``fmfc bag play`` plays and when: the topics its patterns select, and the schedule
of messages and /clock ticks in bag time. The player node (``fmfc_ros.nodes.bag_player``)
publishes what this module hands it; no ROS here.

Topic patterns are regular expressions matched against *whole name components*: a
pattern selects a topic if it matches, in full, the topic's full name
(``/hummingbird/command/trajectory``) or any run of whole components of it: a name
relative to some namespace (``command/trajectory``, ``trajectory``) or a namespace the
topic lives in (``odometry_sensor1``, ``command``, ``hummingbird``, ``/hummingbird``).
So the names a RotorS user types, relative to the vehicle's namespace, work as they are;
a pattern never matches part of a component (``odom`` selects nothing, ``odom.*`` both
odometries) and ``.*`` selects everything.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterable, Iterator, Sequence

from fmfc_ros.bag.writer import BagError
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec

CLOCK_TOPIC = '/clock'


@dataclass(frozen=True)
class TopicPattern:
    """One ``--topics`` / ``--exclude`` pattern."""

    text: str
    regex: re.Pattern

    @classmethod
    def parse(cls, option: str, text: str) -> 'TopicPattern':
        try:
            return cls(text, re.compile(text))
        except re.error as exc:
            raise BagError(f'{option} {text!r} is not a regular expression ({exc})') from exc

    def matches(self, topic: str) -> bool:
        return any(self.regex.fullmatch(name) for name in name_forms(topic))


def name_forms(topic: str) -> list[str]:
    """The full name and every run of whole components of it (the absolute namespaces
    with their leading slash too), longest first."""
    parts = [p for p in topic.split('/') if p]
    forms = [topic]
    for length in range(len(parts), 0, -1):
        for start in range(len(parts) - length + 1):
            run = '/'.join(parts[start:start + length])
            forms.append(run)
            if start == 0:
                forms.append('/' + run)
    return list(dict.fromkeys(forms))


def parse_patterns(option: str, texts: Iterable[str] | None) -> tuple[TopicPattern, ...]:
    return tuple(TopicPattern.parse(option, t) for t in texts or ())


@dataclass(frozen=True)
class Selection:
    topics: tuple[str, ...]            # full names to play, sorted
    unused_excludes: tuple[str, ...]   # --exclude patterns that matched no topic


def select_topics(names: Iterable[str], include: Sequence[TopicPattern],
                  exclude: Sequence[TopicPattern], clock: bool) -> Selection:
    """The recorded topics to play. Refused, with one line naming the pattern: a
    ``--topics`` pattern that matches no topic of the bag, and a selection that leaves
    nothing to play. With ``clock`` the recorded /clock is never played (the player
    publishes its own), and an empty selection is allowed (only /clock then)."""
    names = sorted(names)
    listing = ', '.join(names) or 'no topics'
    unmatched = [p.text for p in include if not any(p.matches(n) for n in names)]
    if unmatched:
        raise BagError(f'--topics {" ".join(unmatched)}: no topic of the bag matches (a pattern '
                       'must match a full name, a relative name or a namespace, in whole '
                       f'components; the bag has: {listing})')
    selected = [n for n in names
                if (not include or any(p.matches(n) for p in include))
                and not any(p.matches(n) for p in exclude)
                and not (clock and n == CLOCK_TOPIC)]
    if not selected and not clock:
        raise BagError(f'nothing to play: --topics/--exclude leave no topic (the bag has: '
                       f'{listing})')
    unused = tuple(p.text for p in exclude if not any(p.matches(n) for n in names))
    return Selection(tuple(selected), unused)


#: ``fmfc bag play --rate`` and ``--wait-for-subscribers``.
RATE_SPEC = Spec('rate', 'float', 'speed factor of the playback', low=0.0, low_open=True,
                 high=1.0e6)
WAIT_SPEC = Spec('wait_for_subscribers_s', 'float', 'wall time to wait for subscribers', 's',
                 low=0.0, high=1.0e6)


def _checked(spec: Spec, value: float, option: str, reason: str) -> float:
    try:
        return spec.check(value, option)
    except ParameterError:
        raise BagError(f'{option} {value:g}{reason} accepted: {spec.accepted()}') from None


def check_rate(rate: float) -> float:
    return _checked(RATE_SPEC, rate, '--rate', ' must be a positive finite number;')


def check_wait(seconds: float) -> float:
    return _checked(WAIT_SPEC, seconds, '--wait-for-subscribers', ':')


@dataclass(frozen=True)
class Due:
    """One thing to publish: a recorded message (``topic``, ``data``) or, with
    ``topic`` None, a /clock tick for ``bag_ns``; due at ``bag_ns`` of bag time."""

    bag_ns: int
    topic: str | None = None
    data: bytes | None = None


def schedule(messages: Iterable[tuple[str, int, bytes]], start_ns: int, end_ns: int,
             clock_period_ns: int | None = None) -> Iterator[Due]:
    """The messages in file order, each due at its log time; with ``clock_period_ns``,
    /clock ticks from ``start_ns`` every period up to ``end_ns``, each before the
    messages logged at or after it (a message logged at t was received once the clock
    read t)."""
    next_tick = start_ns
    for topic, log_ns, data in messages:
        if clock_period_ns:
            while next_tick <= log_ns:
                yield Due(next_tick)
                next_tick += clock_period_ns
        yield Due(log_ns, topic, data)
    if clock_period_ns:
        while next_tick <= end_ns:
            yield Due(next_tick)
            next_tick += clock_period_ns


def wall_offset_s(bag_ns: int, start_ns: int, rate: float) -> float:
    """Seconds of wall time after the start of a pass at which ``bag_ns`` is due."""
    return max(0, bag_ns - start_ns) / 1e9 / rate
