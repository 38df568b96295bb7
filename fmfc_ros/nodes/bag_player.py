"""bag_player: republish a bag's messages with their original timing (``fmfc bag play``).

Each selected topic (``fmfc_ros.bag.selection.select_topics``) gets a publisher of its
recorded type and QoS (reliability and durability as the original publishers offered
them); the messages go out as the exact bytes recorded, in file order, at their recorded
(log) times divided by ``rate``. With ``clock`` the player publishes /clock from the
bag's time (every ``clock_period_s`` of bag time, whatever the rate) and does not replay
the recorded /clock, so nodes with ``use_sim_time`` follow the replay.

With ``wait_for_subscribers_s`` it starts once every topic has a reader (and each node of
``wait_for_nodes`` reads), every reader it sees is matched, and that has not changed for
``SETTLE_S`` (``wait_for_subscribers``). At the end
it waits (up to ``ACK_TIMEOUT_S``) until its readers have acknowledged every
message of a reliable topic, so the last ones are not lost with the process.

Stops: the loops poll ``fmfc_ros.runtime.stop`` (SIGINT, SIGTERM), never sleeping more than
``POLL_S`` at a time, so the player ends where it stands, waiting or playing.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from fmfc_ros.runtime import stop
from fmfc_ros.bag.selection import CLOCK_TOPIC, schedule, wall_offset_s
from fmfc_ros.bag.reader import BagReader
from fmfc_ros.messages.types import message_class
from fmfc_ros.bag.writer import BagError
from fmfc_ros.messages.cdr import encode_clock
from fmfc_ros.runtime.qos import default_qos, replay_qos

POLL_S = 0.05
#: At the end, how long to wait for the readers to acknowledge what was published
#: (reliable topics): without it the last messages die with the process.
ACK_TIMEOUT_S = 5.0
#: With ``wait_for_subscribers_s``: how long the set of matched readers must stay the
#: same before playing starts.
SETTLE_S = 1.0


@dataclass(frozen=True)
class PlayOptions:
    rate: float = 1.0
    clock: bool = False
    clock_period_s: float = 0.01
    loop: bool = False
    wait_for_subscribers_s: float = 0.0   # wait up to this for each topic to have a reader
    wait_for_nodes: tuple[str, ...] = ()  # ... and for these nodes (full names) to read


def sleep_until(deadline: float) -> bool:
    """Sleep until ``time.monotonic()`` reaches ``deadline``; False if a stop came first."""
    while not stop.requested():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return True
        time.sleep(min(remaining, POLL_S))
    return False


def missing_nodes(wanted: tuple[str, ...], readers: frozenset[str]) -> list[str]:
    """The nodes of ``wanted`` that are not among ``readers`` (full names): a name with a
    leading slash is a full name, one without is relative to any namespace."""
    def reads(name: str) -> bool:
        if name.startswith('/'):
            return name.rstrip('/') in readers
        return any(r.endswith('/' + name.rstrip('/')) for r in readers)
    return [n for n in wanted if not reads(n)]


class BagPlayer(Node):
    def __init__(self, reader: BagReader, topics: tuple[str, ...], options: PlayOptions) -> None:
        super().__init__('bag_player')
        self.options = options
        self.reader = reader
        recorded = reader.topics()
        self.publishers_by_topic = {
            topic: self.create_publisher(message_class(recorded[topic].type), topic,
                                         replay_qos(recorded[topic].offered_qos_profiles))
            for topic in topics}
        self.clock_publisher = None
        if options.clock:
            # What the recorded /clock offered (the simulator's), else reliable, volatile.
            clock_qos = (replay_qos(recorded[CLOCK_TOPIC].offered_qos_profiles, depth=10)
                         if CLOCK_TOPIC in recorded else default_qos(10))
            self.clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, clock_qos)
        self.published = {topic: 0 for topic in self.publishers_by_topic}
        self.clock_ticks = 0
        self.passes = 0

    def _all_publishers(self):
        extra = [self.clock_publisher] if self.clock_publisher is not None else []
        return list(self.publishers_by_topic.values()) + extra

    def wait_for_subscribers(self) -> bool:
        """Wait up to ``wait_for_subscribers_s`` until every topic (and /clock) has a
        subscriber, every node of ``wait_for_nodes`` reads one of them, every reader this
        player sees is matched, and then no reader has come or gone for ``SETTLE_S``;
        False if a stop came first.

        A volatile reader gets only what is sent after this player's writer has matched
        it. When several nodes read a topic (a controller and a recorder), the first match
        says nothing about the others, and a node discovered late (a busy machine: over a
        second here) is not waited for unless it is named in ``wait_for_nodes``."""
        deadline = time.monotonic() + self.options.wait_for_subscribers_s
        self.get_logger().info(f'waiting up to {self.options.wait_for_subscribers_s:g} s for '
                               f'readers of {len(self._all_publishers())} topics')
        state, since = None, time.monotonic()
        while not stop.requested():
            now = time.monotonic()
            current = self._reader_state()
            if current != state:
                state, since = current, now
            counts, readers, matched = state
            missing = missing_nodes(self.options.wait_for_nodes, readers)
            if all(counts) and matched and not missing and now - since >= SETTLE_S:
                return True
            if now >= deadline:
                if missing:
                    raise BagError(f'waited {self.options.wait_for_subscribers_s:g} s for '
                                   f'{", ".join(missing)} to read the played topics; it did '
                                   f'not (readers: {", ".join(sorted(readers)) or "none"}): '
                                   'nothing played')
                return True
            time.sleep(POLL_S)
        return False

    def _reader_state(self):
        """(matched readers per publisher, the nodes reading any of them, whether every
        reader seen is matched)."""
        counts, readers, matched = [], set(), True
        for publisher in self._all_publishers():
            infos = self.get_subscriptions_info_by_topic(publisher.topic_name)
            count = publisher.get_subscription_count()
            counts.append(count)
            readers |= {f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos}
            matched = matched and count >= len(infos)
        return counts, frozenset(readers), matched

    def play(self) -> bool:
        """Play (again and again with ``loop``) until the end or a stop; True if it played
        to the end."""
        if self.options.wait_for_subscribers_s > 0 and not self.wait_for_subscribers():
            return False
        while True:
            if not self._play_once():
                return False
            self.passes += 1
            if not self.options.loop:
                return self.wait_for_acknowledgements()

    def wait_for_acknowledgements(self) -> bool:
        """Wait up to ``ACK_TIMEOUT_S`` until every reader has acknowledged every message
        (a reader that never does, e.g. one that went away, does not hold the player
        longer; the topics still waiting are named on stderr, since what a reader has not
        acknowledged by then may be lost with this process); False if a stop came first."""
        deadline = time.monotonic() + ACK_TIMEOUT_S
        pending = self._all_publishers()
        while pending and time.monotonic() < deadline:
            if stop.requested():
                return False
            pending = [p for p in pending
                       if not p.wait_for_all_acked(Duration(nanoseconds=int(POLL_S * 1e9)))]
        if pending:
            topics = ', '.join(sorted(p.topic_name for p in pending))
            self.get_logger().warning(
                f'after {ACK_TIMEOUT_S:g} s not every reader had acknowledged every message '
                f'of {topics}: what they have not received is lost')
        return not stop.requested()

    def _play_once(self) -> bool:
        start_wall = time.monotonic()
        start_bag, rate = self.reader.start_ns, self.options.rate
        clock_step = (int(round(self.options.clock_period_s * 1e9))
                      if self.clock_publisher is not None else None)
        topics = set(self.publishers_by_topic)
        for due in schedule(self.reader.messages(topics), start_bag, self.reader.end_ns,
                            clock_step):
            if not sleep_until(start_wall + wall_offset_s(due.bag_ns, start_bag, rate)):
                return False
            if due.topic is None:
                self.clock_publisher.publish(encode_clock(due.bag_ns))
                self.clock_ticks += 1
            else:
                self.publishers_by_topic[due.topic].publish(due.data)
                self.published[due.topic] += 1
        return True
