"""attitude_controller: attitude/thrust command + odometry -> rotor speeds.

Subscribes ``command/attitude_thrust`` and ``odometry_sensor1/odometry``; publishes
``command/motor_speed`` (JointState rotor_0..rotor_{N-1}, one per rotor of the
vehicle, ``velocity`` in rad/s), the
topic RotorS's motor models listen to, and its internals on ``attitude_controller/state``.
``controller_type`` selects today's attitude PID (``pid``) or Kamel et al.'s (``mav_pid``,
which follows the command's yaw rate). What happens at each step, the failsafes on a
stale command or stale odometry included, is ``fmfc_ros.loops.attitude.AttitudeLoop``.
"""
from __future__ import annotations

from sensor_msgs.msg import JointState

from fmfc_ros.control.factory import warm_up_attitude_controllers
from fmfc_ros.loops.attitude import AttitudeLoop
from fmfc_ros.runtime.process import run_node
from fmfc_ros.nodes.controller import ControllerNode
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError


class AttitudeControllerNode(ControllerNode):
    executable = 'attitude_controller'
    command_key = 'motor_speed'
    state_key = 'attitude_state'

    def __init__(self) -> None:
        super().__init__()
        # Raw: decoded straight from CDR (fmfc_ros.messages.cdr, the outcome of the message path).
        self.create_subscription(JointState, self.topic('attitude_thrust'), self._on_command_cdr,
                                 self.input_qos(), raw=True)
        self.start_handshake([self.topic('odometry'), self.topic('attitude_thrust')])

    def warm_up(self, params) -> None:
        warm_up_attitude_controllers(params, self.where)

    def make_loop(self, params) -> AttitudeLoop:
        return AttitudeLoop(params, self.where)

    def partner_ready(self, stamp_ns: int) -> bool:
        return self.loop.command_ready(stamp_ns)

    def encode_command(self, command) -> bytes:
        return cdr.encode_motor_speed(command)

    def _on_command_cdr(self, data: bytes) -> None:
        try:
            command = cdr.decode_attitude_thrust(data)
        except MessageError as exc:
            self.rejections('command-shape', f'attitude/thrust command refused: {exc}')
            return
        if command == self.loop.command:
            return   # a latched repeat of the command in force
        reason = self.stamp_too_far_ahead(command.stamp_ns) or self.loop.take_command(command)
        if reason:
            self.rejections('command-stamp', f'attitude/thrust command refused: {reason}')
            return
        self._step()


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, args)
