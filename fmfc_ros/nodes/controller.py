"""What the position and attitude controller nodes share: a loop core
(``fmfc_ros.loops``) fed by odometry paired with a partner input by stamp, a watch on
/clock for stale odometry, a command and a state output, and run-time parameters that
reconfigure the loop (refused with the loop's reason).

Lockstep heals a lost message by resending: the simulator sends an instant's odometry
again while that instant's motor command is late. A controller that already answered that
odometry sends its command for it again, since what was lost may be its command (or the
wake-up for it) further down the loop; every reader ignores an exact repeat.

The odometry subscription is raw: only samples of control instants (stamp a multiple of
the control period) are decoded (fmfc_ros.messages.cdr, the fields the loop uses), since a faster
sensor (``odometry_rate_multiplier``) would otherwise cost a full deserialisation per
sample that is then dropped. Commands and states go out as CDR bytes from fmfc_ros.messages.cdr's
encoders (the bytes ``publish(msg)`` sends, tested byte for byte in test_cdr): building
the Python message was about a fifth of a publishing node's CPU.
"""
from __future__ import annotations

from typing import Any

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState

from fmfc_ros.loops.pairing import StampedPairing, input_timeout_s
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError, cdr_header_stamp_ns
from fmfc_ros.params.files import ParameterError
from fmfc_ros.runtime.node import FmfcNode


class ControllerNode(FmfcNode):
    """Base of position_controller and attitude_controller."""

    #: Topic keys of the command output and the state output.
    command_key = ''
    state_key = ''

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.warm_up(params)
        self.loop = self.make_loop(params)
        self.period_ns = self.loop.period_ns
        self.pairing = StampedPairing(self.partner_ready, input_timeout_s(params, self.where))
        self.command_publisher = self.latched_publisher(self.command_type, self.command_key)
        self.state_publisher = self.latched_publisher(JointState, self.state_key)
        self.create_subscription(Odometry, self.topic('odometry'), self._on_odometry_cdr,
                                 self.odometry_qos(), raw=True)
        self.create_timer(0.05, self._step, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Staleness is judged in sim time, at every tick of /clock.
        self.create_subscription(ClockMessage, '/clock', self._on_clock_cdr, self.clock_qos(),
                                 raw=True)
        self.own_the_clock()

    # -- what a controller node provides ---------------------------------------------------
    command_type: type = JointState

    def warm_up(self, params: dict[str, Any]) -> None:
        """Compile the controllers' kernels before the node announces itself."""

    def make_loop(self, params: dict[str, Any]):
        raise NotImplementedError

    def partner_ready(self, stamp_ns: int) -> bool:
        raise NotImplementedError

    def encode_command(self, command) -> bytes:
        """The command's CDR bytes (fmfc_ros.messages.cdr)."""
        raise NotImplementedError

    # -- inputs --------------------------------------------------------------------------
    def _on_odometry_cdr(self, data: bytes) -> None:
        try:
            stamp_ns = cdr_header_stamp_ns(data)
        except MessageError as exc:
            self.rejections('odometry-shape', f'odometry refused: {exc}')
            return
        if stamp_ns % self.period_ns:
            return  # odometry between control instants (a faster sensor): not for control
        try:
            odom = cdr.decode_odometry(data)
        except MessageError as exc:
            self.rejections('odometry-shape', f'odometry refused: {exc}')
            return
        if self.pairing.answered(odom):
            self._answer_again(odom.stamp_ns)
            return
        reason = self.stamp_too_far_ahead(odom.stamp_ns) or self.pairing.offer(odom)
        if reason:
            self.rejections('odometry-stamp', f'odometry refused: {reason}')
            return
        self._step()

    def _on_clock_cdr(self, data: bytes) -> None:
        try:
            now_ns = cdr.decode_clock(data)
        except MessageError as exc:
            self.rejections('clock-shape', f'/clock tick refused: {exc}')
            return
        self.take_sim_time(now_ns)
        command = self.loop.tick(now_ns)
        self.log_events(self.loop.events.drain())
        if command is not None:
            self._publish(command)

    # -- the step ----------------------------------------------------------------------
    def _step(self) -> None:
        """Every sample the pairing has ready, oldest first."""
        while True:
            odom, overdue = self.pairing.take()
            if odom is None:
                return
            command = self.loop.step(odom, overdue)
            self.log_events(self.loop.events.drain())
            if command is not None:
                self._publish(command)

    def _answer_again(self, stamp_ns: int) -> None:
        """The odometry of ``stamp_ns`` came again: send its command again, if it was sent."""
        last = self.command_publisher.last
        if last is None or cdr_header_stamp_ns(last) != stamp_ns:
            return
        self.command_publisher.publish(last)
        self.rejections('resend', f'odometry for t = {stamp_ns / 1e9:.3f} s again (its command '
                        f'is late downstream): sending the command again', level='info')

    def _publish(self, command) -> None:
        self.command_publisher.publish(self.encode_command(command))
        self.state_publisher.publish(cdr.encode_state(command.stamp_ns, self.loop.state_names,
                                                      self.loop.state_values()))

    # -- run-time parameters -----------------------------------------------------------------
    def validate_changes(self, changes: dict[str, Any]) -> str | None:
        merged = {**self.parameter_values(), **changes}
        try:
            self.make_loop(merged)
            input_timeout_s(merged, self.where)
        except (ParameterError, ValueError) as exc:
            return str(exc)
        return None

    def apply_changes(self, changes: dict[str, Any]) -> None:
        params = self.parameter_values()
        self.pairing.timeout_s = input_timeout_s(params, self.where)
        self.loop.reconfigure(params)
