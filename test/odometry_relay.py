"""A faulty odometry link for the failsafe tests, as its own process (so it adds no more
latency than any other hop): relays nav_msgs/Odometry from one topic to another and
drops the messages stamped within [drop_from_s, drop_until_s) of sim time. It is a hop
of the control loop, so the tests start it under the loop's scheduling prefix; it reads
only the stamp of each message (wire.cdr_header_stamp_ns), as the controllers do. It takes
the package's Fast DDS profile, as the nodes around it do: listening on a shared-memory
port, the one default-profile participant inside a loop test was the one a port damaged by
a process killed in another test could cut from the loop (docs/graph.md; a fresh-clone
run's controller never saw the relay's publisher in 60 s, cause not shown).

    python test/odometry_relay.py IN_TOPIC OUT_TOPIC DROP_FROM_S DROP_UNTIL_S
"""
import os
import sys

import rclpy
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.executors import ExternalShutdownException

from fmfc_ros.runtime import shm_ports
from fmfc_ros.runtime.dds_profile import with_package_profile
from fmfc_ros.runtime.executor import make_executor
from fmfc_ros.messages.wire import cdr_header_stamp_ns


def main() -> int:
    in_topic, out_topic = sys.argv[1], sys.argv[2]
    drop_from_ns, drop_until_ns = (int(float(v) * 1e9) for v in sys.argv[3:5])
    shm_ports.heal('odometry_relay')
    with_package_profile(os.environ)
    rclpy.init()
    node = rclpy.create_node('odometry_relay')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publisher = node.create_publisher(Odometry, out_topic, qos)

    def relay(raw: bytes) -> None:
        stamp = cdr_header_stamp_ns(raw)
        if not drop_from_ns <= stamp < drop_until_ns:
            publisher.publish(raw)
    node.create_subscription(Odometry, in_topic, relay, qos, raw=True)
    executor = make_executor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass   # SIGTERM / SIGINT from the test: a normal end
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
