"""Latched publishers: the last sample goes out again whenever a subscriber matches that
was not matched when it went out.

A reader that matched late, or a node restarted mid-run, has the current value at once
without asking for transient-local (which would match no volatile writer of other
people's graphs); readers ignore such repeats (same stamp, same content). A match event
that arrives after a sample the reader already got (the event is delivered by the
executor, later than the match itself on a loaded machine) sends nothing: a recorder
would keep the copy.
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
        #: Matched readers when the last sample went out (they all have it).
        self._readers_at_last = 0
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
        if self._snapshot is None:
            self._readers_at_last = self.publisher.get_subscription_count()
        self.count += 1

    def _matched(self, info) -> None:
        if info.current_count_change <= 0:
            return
        if self._snapshot is None and self._last is not None \
                and info.current_count <= self._readers_at_last:
            # Matched before the last sample went out, which it then got: the match event
            # only came late (on a loaded machine, during the flight). Sent again, the
            # recorder held it twice (a fresh-clone run: wind_speed received 3173 times,
            # published 3172).
            return
        again = self._snapshot() if self._snapshot is not None else self._last
        if again is not None:
            self.publisher.publish(again)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def wait_for_all_acked(self, timeout) -> bool:
        return self.publisher.wait_for_all_acked(timeout)
