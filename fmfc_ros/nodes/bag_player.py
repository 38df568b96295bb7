"""bag_player: republish a bag's messages with their original timing (``fmfc bag play``).

Each recorded topic gets a publisher of its recorded type and QoS (reliability and
durability as the original publishers offered them); the messages go out as the exact
bytes recorded, at their recorded (log) times scaled by ``rate``. With ``clock`` the
player publishes /clock from the bag's time (every ``clock_period_s`` of bag time) and
does not replay the recorded /clock, so nodes with ``use_sim_time`` follow the replay.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from fmfc_ros.bag.reader import BagReader, message_class
from fmfc_ros.wire import clock_message


@dataclass(frozen=True)
class PlayOptions:
    rate: float = 1.0
    clock: bool = False
    clock_period_s: float = 0.01
    topics: tuple[str, ...] = ()          # regular expressions; empty plays every topic
    exclude: tuple[str, ...] = ()
    loop: bool = False
    wait_for_subscribers_s: float = 0.0   # wait up to this for each topic to have a reader


def qos_from_bag(text: str, depth: int = 1000) -> QoSProfile:
    profiles = yaml.safe_load(text or '[]') or []
    reliable = all(str(p.get('reliability', 'reliable')) in ('reliable', '1') for p in profiles)
    durable = bool(profiles) and all(str(p.get('durability', '')) in ('transient_local', '1')
                                     for p in profiles)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                      else DurabilityPolicy.VOLATILE)


class BagPlayer(Node):
    def __init__(self, bag: Path, options: PlayOptions) -> None:
        super().__init__('bag_player')
        self.options = options
        self.reader = BagReader(bag)
        include = [re.compile(p) for p in options.topics]
        exclude = [re.compile(p) for p in options.exclude]
        if options.clock:
            exclude.append(re.compile('/clock'))
        self.publishers_by_topic = {}
        for topic, info in self.reader.topics().items():
            if include and not any(p.fullmatch(topic) for p in include):
                continue
            if any(p.fullmatch(topic) for p in exclude):
                continue
            self.publishers_by_topic[topic] = self.create_publisher(
                message_class(info.type), topic, qos_from_bag(info.offered_qos_profiles))
        self.clock_publisher = self.create_publisher(Clock, '/clock', 10) if options.clock else None
        self.published = {topic: 0 for topic in self.publishers_by_topic}

    def _wait(self, until: float) -> None:
        while True:
            remaining = until - time.monotonic()
            if remaining <= 0:
                return
            rclpy.spin_once(self, timeout_sec=min(remaining, 0.05))

    def wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.options.wait_for_subscribers_s
        while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in self.publishers_by_topic.values()):
            rclpy.spin_once(self, timeout_sec=0.05)

    def play(self) -> dict[str, int]:
        if self.options.wait_for_subscribers_s > 0:
            self.wait_for_subscribers()
        while True:
            self._play_once()
            if not self.options.loop or not rclpy.ok():
                return self.published

    def _play_once(self) -> None:
        topics = set(self.publishers_by_topic)
        start_wall = time.monotonic()
        start_bag = self.reader.start_ns
        rate = self.options.rate
        next_clock = start_bag
        clock_step = int(self.options.clock_period_s * 1e9)
        for topic, log_time, data in self.reader.messages(topics):
            if not rclpy.ok():
                return
            if self.clock_publisher is not None:
                while next_clock <= log_time:
                    self._wait(start_wall + (next_clock - start_bag) / 1e9 / rate)
                    self.clock_publisher.publish(clock_message(next_clock))
                    next_clock += clock_step
            self._wait(start_wall + (log_time - start_bag) / 1e9 / rate)
            self.publishers_by_topic[topic].publish(data)
            self.published[topic] += 1

    def destroy_node(self) -> None:
        self.reader.close()
        super().destroy_node()
