"""metrics_recorder: ISE and ISCI computed online from the graph's own messages.

Pairs, by stamp, the ground truth (``ground_truth/odometry``), the reference in force
(``command/trajectory`` and ``command/pose``, queued exactly as the position controller
queues them) and the commanded thrust (``command/attitude_thrust``), and feeds them in
stamp order to the same ``TrackingMetrics`` the engine uses. Publishes the running
figures on ``metrics`` (diagnostic_msgs/DiagnosticArray, header stamp = the last sample
included) every ``publish_period_s`` of sim time, and writes a JSON summary at shutdown
when ``summary_path`` is set.
"""
from __future__ import annotations

import json
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.loop import CONTROL_RATE_SPEC, control_period_ns
from fmfc_ros.metrics import TrackingMetrics
from fmfc_ros.nodes.base import FmfcNode, run_node, spec_table
from fmfc_ros.reference_queue import ReferenceQueue
from fmfc_ros.samples import NS_PER_S, seconds
from fmfc_ros.spec import Spec
from fmfc_ros.wire import (MessageError, attitude_thrust_command, from_time, metrics_message,
                           pose_reference, reference_samples)

SPECS = spec_table((
    Spec('summary_path', 'str', 'JSON summary written at shutdown (\'\' for none)'),
    Spec('reference_stream', 'bool', 'a trajectory generator is part of the graph: wait for '
         'the reference of every stamp'),
    Spec('publish_period_s', 'float', 'sim time between metrics messages', 's',
         low=0.0, low_open=True, high=3600.0),
    CONTROL_RATE_SPEC,
))


class MetricsRecorderNode(FmfcNode):
    executable = 'metrics_recorder'

    def __init__(self) -> None:
        super().__init__('metrics_recorder', SPECS)
        params = self.parameter_values()
        where = f'node {self.get_fully_qualified_name()}'
        self.period_ns = control_period_ns(params, where)
        self.metrics = TrackingMetrics(seconds(self.period_ns))
        self.summary_path = params['summary_path']
        self.publish_every = max(1, int(round(params['publish_period_s'] * NS_PER_S / self.period_ns)))
        self.queue = ReferenceQueue()
        self._truth: dict[int, tuple[float, float, float]] = {}
        self._thrust: dict[int, float] = {}
        self.received = {'ground_truth': 0, 'trajectory': 0, 'pose': 0, 'attitude_thrust': 0}
        self.refused = {'trajectory': 0, 'attitude_thrust': 0}
        self._last_stamp_ns = -1
        self._held_thrust = 0.0
        self.unpaired = 0   # samples counted with the held thrust (no command for them)
        self.final: dict[str, list[float]] = {}
        self._reference_stream = params['reference_stream']
        self.publisher = self.create_publisher(DiagnosticArray, self.topic('metrics'),
                                               self.output_qos())
        self.create_subscription(Odometry, self.topic('ground_truth'), self._on_truth,
                                 self.input_qos())
        self.create_subscription(MultiDOFJointTrajectory, self.topic('trajectory'),
                                 self._on_trajectory, self.input_qos())
        self.create_subscription(PoseStamped, self.topic('pose'), self._on_pose,
                                 self.input_qos('volatile'))
        self.create_subscription(JointState, self.topic('attitude_thrust'), self._on_command,
                                 self.input_qos())
        inputs = [self.topic('ground_truth'), self.topic('attitude_thrust')]
        self.announce_ready_when_inputs_seen(
            inputs + ([self.topic('trajectory')] if self._reference_stream else []))

    def _on_truth(self, msg: Odometry) -> None:
        self.received['ground_truth'] += 1
        p = msg.pose.pose.position
        self._truth[from_time(msg.header.stamp)] = (p.x, p.y, p.z)
        self._advance()

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        self.received['trajectory'] += 1
        try:
            self.queue.push(reference_samples(msg, self.get_clock().now().nanoseconds))
        except MessageError:
            self.refused['trajectory'] += 1
            return
        self._advance()

    def _on_pose(self, msg: PoseStamped) -> None:
        self.received['pose'] += 1
        self.queue.push([pose_reference(msg, self.get_clock().now().nanoseconds)])
        self._advance()

    def _on_command(self, msg: JointState) -> None:
        self.received['attitude_thrust'] += 1
        try:
            command = attitude_thrust_command(msg)
        except MessageError:
            self.refused['attitude_thrust'] += 1
            return
        self._thrust[command.stamp_ns] = command.thrust_n
        self._advance()

    def _advance(self) -> None:
        """Add every sample whose inputs are final, in stamp order.

        A stamp's thrust is final when its command arrived, or when a later command did
        (the controller skipped that odometry, as it may in real time): the vehicle then
        flew on the previous command, held, and that is the thrust counted.
        """
        while self._truth:
            stamp = min(self._truth)
            thrust = self._thrust.get(stamp)
            if thrust is None:
                if not any(s > stamp for s in self._thrust):
                    break
                thrust = self._held_thrust
                self.unpaired += 1
            if self._reference_stream and not self.queue.covers(stamp):
                break
            ref = self.queue.at(stamp)
            position = self._truth.pop(stamp)
            self._thrust.pop(stamp, None)
            if ref is not None and stamp > self._last_stamp_ns:
                self.metrics.add(stamp, position, ref.position_m, thrust)
                self._last_stamp_ns = stamp
                self._held_thrust = thrust
                self.final = {'final_position_m': list(position),
                              'final_reference_m': list(ref.position_m)}
                if self.metrics.samples % self.publish_every == 0:
                    self._publish(stamp)
        # Commands whose ground truth was already consumed (or never came) are dropped.
        for stamp in [s for s in self._thrust if s <= self._last_stamp_ns]:
            del self._thrust[stamp]

    def activity(self) -> int:
        """Messages received so far (the drain at shutdown waits for this to settle)."""
        return sum(self.received.values())

    def summary(self) -> dict:
        return {**self.metrics.result().as_dict(), **self.final, 'held_thrust_samples': self.unpaired,
                'received': dict(self.received), 'refused': dict(self.refused)}

    def _publish(self, stamp: int) -> None:
        r = self.metrics.result()
        self.publisher.publish(metrics_message(stamp, 'fmfc_ros/tracking', {
            'ise': r.ise, 'isci': r.isci, 'samples': r.samples,
            'rms_error_x_m': r.rms_error_m[0], 'rms_error_y_m': r.rms_error_m[1],
            'rms_error_z_m': r.rms_error_m[2]}))

    def shutdown(self) -> None:
        if self.metrics.samples:
            self._publish(self.metrics.result().last_stamp_ns)
        if self.summary_path:
            path = Path(self.summary_path)
            path.write_text(json.dumps(self.summary(), indent=2) + '\n')
            self.get_logger().info(f'summary written to {path}')


def main(args=None) -> int:
    # SIGINT / SIGTERM end the run after the messages already sent have been processed.
    return run_node(MetricsRecorderNode, args, drain_on_signal=True)


if __name__ == '__main__':
    raise SystemExit(main())
