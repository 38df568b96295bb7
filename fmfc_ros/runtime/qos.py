"""The QoS profiles of the package's publishers and subscriptions (one home for the rule).

- Inputs are reliable and volatile, keep-last ``qos.depth``: any publisher that offers
  reliable delivery matches them, rclpy's and rclcpp's defaults included (a
  transient-local reader would match no volatile writer). Odometry may be best effort
  (``qos.odometry_reliability``), so that sensor-data publishers match too.
- Outputs offer reliable and transient-local: latched (``runtime.publishers``), so a late
  reader asking for transient-local gets the last sample from DDS, and a volatile one
  from the republish on match.
- /clock as rclpy's own time source takes it: best effort, volatile; a lost tick is made
  up by the next.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fmfc_ros.graph.topics import QosSettings

CLOCK_DEPTH = 10


def output_qos(settings: QosSettings, depth_scale: int = 1) -> QoSProfile:
    return QoSProfile(depth=settings.depth * depth_scale, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def input_qos(settings: QosSettings, depth: int | None = None) -> QoSProfile:
    """Reliable, volatile: matches any publisher that offers reliable delivery."""
    return QoSProfile(depth=depth or settings.depth, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


def odometry_qos(settings: QosSettings, depth: int | None = None) -> QoSProfile:
    """``input_qos``, best effort if ``qos.odometry_reliability`` says so."""
    qos = input_qos(settings, depth)
    if settings.odometry_best_effort:
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    return qos


def clock_qos() -> QoSProfile:
    return QoSProfile(depth=CLOCK_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


def viewer_qos(settings: QosSettings) -> QoSProfile:
    """A viewer's subscription (the Foxglove bridge): best effort and volatile, which every
    publisher matches; a viewer would rather drop a sample than slow the graph."""
    return QoSProfile(depth=settings.depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def _profile(reliable: bool, durable: bool, depth: int) -> QoSProfile:
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                      else DurabilityPolicy.VOLATILE)


def recording_qos(publishers, depth: int) -> QoSProfile:
    """What a recorder asks of a topic's ``publishers`` (rclpy TopicEndpointInfo), as
    rosbag2 does: reliable and transient-local only if every publisher offers it."""
    durable = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                  for p in publishers)
    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    return _profile(reliable, durable, depth)


def serves(subscription: QoSProfile, offered) -> bool:
    """A subscription of this QoS matches a publisher offering ``offered`` (its QoSProfile):
    a reliable reader needs a reliable writer, a transient-local reader a transient-local one."""
    return ((subscription.reliability != ReliabilityPolicy.RELIABLE
             or offered.reliability == ReliabilityPolicy.RELIABLE)
            and (subscription.durability != DurabilityPolicy.TRANSIENT_LOCAL
                 or offered.durability == DurabilityPolicy.TRANSIENT_LOCAL))


def covering_qos(offered, depth: int) -> QoSProfile:
    """What a recorder asks of a publisher that joined later and that none of its
    subscriptions matches: what the publisher offers (best effort, volatile, ...), so that it
    is recorded from its first matched message (and its history, if transient-local)."""
    return _profile(offered.reliability == ReliabilityPolicy.RELIABLE,
                    offered.durability == DurabilityPolicy.TRANSIENT_LOCAL, depth)


def replay_qos(offered_profiles: str, depth: int = 1000) -> QoSProfile:
    """What a player offers on a recorded topic: reliability and durability as the
    original publishers offered them (``offered_qos_profiles`` of rosbag2's metadata)."""
    import yaml
    profiles = yaml.safe_load(offered_profiles or '[]') or []
    reliable = all(str(p.get('reliability', 'reliable')) in ('reliable', '1') for p in profiles)
    durable = bool(profiles) and all(str(p.get('durability', '')) in ('transient_local', '1')
                                     for p in profiles)
    return _profile(reliable, durable, depth)


def default_qos(depth: int = 10) -> QoSProfile:
    """rclpy's default profile of that depth (reliable, volatile)."""
    return QoSProfile(depth=depth)
