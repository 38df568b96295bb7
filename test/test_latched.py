"""runtime.publishers.LatchedPublisher: the last sample again to a reader that matched
after it went out, and not to one that had it (its match event arrived late)."""
from types import SimpleNamespace

from fmfc_ros.runtime.publishers import LatchedPublisher


class FakePublisher:
    def __init__(self) -> None:
        self.sent, self.readers, self.topic_name = [], 0, '/t'

    def publish(self, msg) -> None:
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return self.readers


class FakeNode:
    def create_publisher(self, msg_type, topic, qos, event_callbacks=None):
        self.publisher = FakePublisher()
        return self.publisher


def _matched(latched, current_count: int, change: int = 1) -> None:
    latched._matched(SimpleNamespace(current_count=current_count, current_count_change=change))


def test_a_reader_matched_after_the_last_sample_gets_it_again():
    node = FakeNode()
    latched = LatchedPublisher(node, object, '/t', None)
    _matched(latched, 1)                    # before any sample: nothing to send
    assert node.publisher.sent == []
    node.publisher.readers = 1
    latched.publish('a')
    node.publisher.readers = 2              # a second reader, after 'a'
    _matched(latched, 2)
    assert node.publisher.sent == ['a', 'a'] and latched.count == 1


def test_a_late_match_event_of_a_reader_that_had_the_sample_sends_nothing():
    node = FakeNode()
    latched = LatchedPublisher(node, object, '/t', None)
    node.publisher.readers = 2              # matched before 'b' went out ...
    latched.publish('b')
    _matched(latched, 2)                    # ... its event comes only now
    _matched(latched, 1, change=-1)         # a reader leaving sends nothing either
    assert node.publisher.sent == ['b']


def test_a_snapshot_publisher_sends_its_window_to_every_new_reader():
    """The trajectory generator's window holds points sent before the last one, which a
    reader matched in between missed: it always goes out again."""
    node = FakeNode()
    latched = LatchedPublisher(node, object, '/t', None, snapshot=lambda: 'window')
    node.publisher.readers = 1
    latched.publish('p')
    _matched(latched, 1)
    assert node.publisher.sent == ['p', 'window']
