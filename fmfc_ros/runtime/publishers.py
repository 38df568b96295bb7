"""Latched publishers: the last sample goes out again whenever a subscriber matches.

A reader that matched late, or a node restarted mid-run, has the current value at once
without asking for transient-local (which would match no volatile writer of other
people's graphs); readers ignore such repeats (same stamp, same content).
"""
from __future__ import annotations

from typing import Any, Callable

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import QoSProfile


class LatchedPublisher:
    """A publisher that sends its last sample again whenever a subscriber matches.

    ``publish`` takes a message or its CDR bytes. ``snapshot``, if given, returns what a
    new subscriber needs instead of the last sample (the trajectory generator's whole
    window ahead of the clock)."""

    def __init__(self, node, msg_type, topic: str, qos: QoSProfile,
                 snapshot: Callable[[], Any] | None = None) -> None:
        self._last: Any = None
        self._snapshot = snapshot
        self.count = 0
        self.publisher = node.create_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(matched=self._matched))

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    @property
    def last(self) -> Any:
        """The last sample published (None before the first)."""
        return self._last

    def publish(self, msg) -> None:
        self.publisher.publish(msg)
        self._last = msg
        self.count += 1

    def _matched(self, info) -> None:
        if info.current_count_change <= 0:
            return
        again = self._snapshot() if self._snapshot is not None else self._last
        if again is not None:
            self.publisher.publish(again)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def wait_for_all_acked(self, timeout) -> bool:
        return self.publisher.wait_for_all_acked(timeout)
