"""position_controller: odometry + reference -> roll, pitch, yaw, thrust (RotorS's
position-controller node, with a swappable outer loop).

Subscribes ``odometry_sensor1/odometry``, ``command/trajectory`` (one-point streams or
RotorS-style multi-point trajectories, queued by time_from_start) and ``command/pose``
(set points). Publishes ``command/attitude_thrust`` (JointState ``roll, pitch, yaw,
thrust, yaw_rate`` in ``position``: rad, rad, rad, N, rad/s) and its internals on
``position_controller/state``. ``controller_type`` (fipd, ipd, fuzzy_pid, or a plugin's)
and the gains can change at run time; the swap is bumpless. What happens at each step,
the failsafe on stale odometry included, is ``fmfc_ros.loops.position.PositionLoop``.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.control.factory import warm_up_position_controllers
from fmfc_ros.loops.position import PositionLoop
from fmfc_ros.runtime.process import run_node
from fmfc_ros.nodes.controller import ControllerNode
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError, pose_reference


class PositionControllerNode(ControllerNode):
    executable = 'position_controller'
    command_key = 'attitude_thrust'
    state_key = 'controller_state'

    def __init__(self) -> None:
        super().__init__()
        self.create_subscription(MultiDOFJointTrajectory, self.topic('trajectory'),
                                 self._on_trajectory_cdr, self.input_qos(), raw=True)
        self.create_subscription(PoseStamped, self.topic('pose'), self._on_pose, self.input_qos())
        inputs = [self.topic('odometry')] + ([self.topic('trajectory')]
                                             if self.loop.reference_stream else [])
        self.start_handshake(inputs, also=self.loop.start_ready,
                             also_name='a first reference (wait_for_reference)')
        self.get_logger().info(f'controller {self.loop.controller.name} ready')

    def warm_up(self, params) -> None:
        warm_up_position_controllers(params, self.where)

    def make_loop(self, params) -> PositionLoop:
        return PositionLoop(params, self.where)

    def partner_ready(self, stamp_ns: int) -> bool:
        return self.loop.reference_ready(stamp_ns)

    def encode_command(self, command) -> bytes:
        return cdr.encode_attitude_thrust(command)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_trajectory_cdr(self, data: bytes) -> None:
        try:
            self.loop.references(cdr.decode_trajectory(data, self._now_ns()))
        except MessageError as exc:
            self.rejections('trajectory', f'trajectory refused: {exc}')
            return
        self._step()

    def _on_pose(self, msg: PoseStamped) -> None:
        self.loop.references([pose_reference(msg, self._now_ns())])
        self._step()


def main(args=None) -> int:
    return run_node(PositionControllerNode, args)
