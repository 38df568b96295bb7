"""position_controller: odometry + reference -> roll, pitch, yaw, thrust (RotorS's
position-controller node, with a swappable outer loop).

Subscribes ``odometry_sensor1/odometry``, ``command/trajectory`` (one-point streams or
RotorS-style multi-point trajectories, queued by time_from_start) and ``command/pose``
(set points). Publishes ``command/attitude_thrust`` (JointState [roll, pitch, yaw,
thrust] in ``position``: rad, rad, rad, N) and its internals on
``position_controller/state``. ``controller_type`` (fipd, ipd, fuzzy_pid) and the gains
can change at run time; the swap is bumpless.

Failsafe (``failsafe.*``, fmfc_ros.control.failsafe): when no odometry has arrived for
``failsafe.stale_after_s`` of sim time, it logs one error, holds the attitude level and
the heading, and commands an open-loop descent from the hover thrust, at every control
instant of the clock, with ``failsafe`` = 1 in its state; when odometry returns it says
so and resumes the controller bumplessly from the failsafe's thrust.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.control.failsafe import (FAILSAFE_INTERNALS, FAILSAFE_SPECS, DescentFailsafe,
                                       FailsafeConfig)
from fmfc_ros.control.factory import (CONTROLLER_TYPE_SPEC, make_position_controller,
                                      warm_up_position_controllers)
from fmfc_ros.control.fuzzy_pid import FUZZY_PID_SPECS
from fmfc_ros.control.model_free import FIPD_SPECS, IPD_SPECS, MODEL_FREE_SPECS
from fmfc_ros.control.position import LIMIT_SPECS, InvalidInputError, estimate_from_odometry
from fmfc_ros.loop import CONTROL_RATE_SPEC, STAMP_LEAD_SPEC, control_period_ns
from fmfc_ros.nodes.base import FmfcNode, run_node, spec_table
from fmfc_ros.nodes.inputs import StampedPairing
from fmfc_ros.paramfile import ParameterError
from fmfc_ros.reference_queue import ReferenceQueue
from fmfc_ros.rotation import yaw_of_quaternion, yaw_quaternion
from fmfc_ros.samples import ReferenceSample
from fmfc_ros.spec import Spec
from fmfc_ros.vehicle import VEHICLE_SPECS, WORLD_SPECS
from fmfc_ros.wire import (MessageError, attitude_thrust_message, from_time, odometry_sample,
                           pose_reference, reference_samples, state_message)

REFERENCE_STREAM_SPEC = Spec('reference_stream', 'bool', 'a trajectory generator is part of the '
                             'graph: wait for it at start and for the reference of every stamp '
                             '(false: use whatever reference is in force, e.g. command/pose)')
INPUT_TIMEOUT_SPEC = Spec('input_timeout_s', 'float', 'wall time to wait for a late input '
                          'before going on with the last one', 's', low=0.0, low_open=True,
                          high=3600.0)

CONTROLLER_SPECS = (CONTROLLER_TYPE_SPEC,) + MODEL_FREE_SPECS + IPD_SPECS + FIPD_SPECS \
    + FUZZY_PID_SPECS + LIMIT_SPECS
SPECS = {**spec_table(CONTROLLER_SPECS, FAILSAFE_SPECS, (CONTROL_RATE_SPEC, STAMP_LEAD_SPEC,
                                                         INPUT_TIMEOUT_SPEC, REFERENCE_STREAM_SPEC)),
         **spec_table(VEHICLE_SPECS, prefix='vehicle.'),
         **spec_table(WORLD_SPECS, prefix='world.')}


class PositionControllerNode(FmfcNode):
    executable = 'position_controller'
    dynamic_parameters = frozenset({s.name for s in CONTROLLER_SPECS + FAILSAFE_SPECS}
                                   | {'input_timeout_s'})

    def __init__(self) -> None:
        super().__init__('position_controller', SPECS)
        self._where = f'node {self.get_fully_qualified_name()}'
        params = self.parameter_values()
        self.period_ns = control_period_ns(params, self._where)
        warm_up_position_controllers(params, self._where)
        self.controller = make_position_controller(params, self._where)
        self.failsafe = self._make_failsafe(params)
        self._last_position: tuple[float, float, float] | None = None
        self._last_odometry_ns: int | None = None
        self._failsafe_stamp_ns = -1
        self._next_controller = None
        self.queue = ReferenceQueue()
        self._hold_reference: ReferenceSample | None = None
        self._reference_stream = params['reference_stream']
        self.pairing = StampedPairing(self._reference_ready, params['input_timeout_s'])
        self.command_publisher = self.create_publisher(JointState, self.topic('attitude_thrust'),
                                                       self.output_qos())
        self.state_publisher = self.create_publisher(JointState, self.topic('controller_state'),
                                                     self.output_qos())
        self.subscribe_control_odometry(self._on_odometry, self.period_ns)
        self.create_subscription(MultiDOFJointTrajectory, self.topic('trajectory'),
                                 self._on_trajectory, self.input_qos())
        self.create_subscription(PoseStamped, self.topic('pose'), self._on_pose,
                                 self.input_qos('volatile'))
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._step_if_overdue, clock=self._steady)
        # Staleness is measured in sim time: checked at every tick of /clock.
        self.create_subscription(ClockMessage, '/clock', self._watch_odometry,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        inputs = [self.topic('odometry')] + ([self.topic('trajectory')] if self._reference_stream else [])
        self.announce_ready_when_inputs_seen(inputs)
        self.get_logger().info(f'controller {self.controller.name} ready')

    # -- inputs --------------------------------------------------------------------------
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            self.queue.push(reference_samples(msg, self._now_ns()))
        except MessageError as exc:
            self.rejections('trajectory', f'trajectory refused: {exc}')
            return
        self._step()

    def _on_pose(self, msg: PoseStamped) -> None:
        self.queue.push([pose_reference(msg, self._now_ns())])
        self._step()

    def _on_odometry(self, msg: Odometry) -> None:
        if from_time(msg.header.stamp) % self.period_ns:
            return  # odometry between control instants (a faster sensor): not for control
        odom = odometry_sample(msg)
        reason = self.stamp_too_far_ahead(odom.stamp_ns) or self.pairing.offer(odom)
        if reason:
            self.rejections('odometry-stamp', f'odometry refused: {reason}')
            return
        self._step()

    def _make_failsafe(self, params) -> DescentFailsafe:
        loop = self.controller.loop
        return DescentFailsafe(FailsafeConfig.from_params(
            params, self._where, loop.gravity_m_s2, loop.max_thrust_n, loop.contact_height_m,
            loop.ground_idle_margin_m))

    def _watch_odometry(self, tick: ClockMessage | None = None) -> None:
        """At each control instant of the clock: fly the failsafe while odometry is stale."""
        now_ns = from_time(tick.clock) if tick is not None else self._now_ns()
        now = now_ns // self.period_ns * self.period_ns
        if not self.failsafe.is_stale(self._last_odometry_ns, now) or now <= self._failsafe_stamp_ns:
            return
        if not self.failsafe.engaged:
            last = self.controller._last_command
            height = None if self._last_position is None else self._last_position[2]
            self.failsafe.engage(now, height)
            self.get_logger().error(
                f'odometry stale: none since t = {self._last_odometry_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: level, descending at {self.failsafe.config.descent_rate_m_s:g} m/s '
                f'from the hover thrust {self.failsafe.hover_thrust_n:.2f} N'
                + ('' if last is not None else ' (no command sent yet: rotors stay stopped)'))
        self._failsafe_stamp_ns = now
        command = self.failsafe.command(now)
        self.command_publisher.publish(attitude_thrust_message(command))
        self._publish_state(now)

    def _reference_ready(self, stamp_ns: int) -> bool:
        """The reference for ``stamp_ns`` is final (always, without a reference stream)."""
        return not self._reference_stream or self.queue.covers(stamp_ns)

    def _step_if_overdue(self) -> None:
        self._step()

    # -- the control step ------------------------------------------------------------------
    def _step(self) -> None:
        odom, overdue = self.pairing.take()
        if odom is None:
            return
        if self.failsafe.engaged:
            try:
                estimate_from_odometry(odom)
            except InvalidInputError as exc:
                self.rejections('input', f'input refused: {exc}; the failsafe keeps flying')
                return
            last = self.failsafe.command(odom.stamp_ns)
            self.failsafe.release()
            self.controller.resume_from(last)
            self._last_odometry_ns = odom.stamp_ns
            self.get_logger().info(f'odometry back at t = {odom.stamp_ns / 1e9:.3f} s: failsafe '
                                   f'off, {self.controller.name} resumes')
        if odom.stamp_ns <= self._failsafe_stamp_ns:
            return  # the failsafe already commanded this instant; the controller takes the next
        if overdue:
            self.rejections('reference-late', f'no reference for t = {odom.stamp_ns / 1e9:.3f} s '
                            f'within {self.pairing.timeout_s} s: using the last one')
        if self._next_controller is not None:
            self._next_controller.start_from(self.controller)
            self.controller, self._next_controller = self._next_controller, None
            self.get_logger().info(f'switched to controller {self.controller.name}')
        ref = self.queue.at(odom.stamp_ns) or self._hold_here(odom)
        try:
            command = self.controller.update(odom, ref)
        except InvalidInputError as exc:
            self.rejections('input', f'input refused: {exc}; sending the safe command')
            command = self.controller.safe_command(odom.stamp_ns)
        else:
            # Only valid odometry counts as fresh: a stream of NaNs goes stale too.
            self._last_odometry_ns = odom.stamp_ns
            self._last_position = odom.position_m
            self.failsafe.observe(command)
        self.command_publisher.publish(attitude_thrust_message(command))
        self._publish_state(odom.stamp_ns)

    def _publish_state(self, stamp_ns: int) -> None:
        values = {**self.controller.internals(), **self.failsafe.internals()}
        self.state_publisher.publish(state_message(
            stamp_ns, self.controller.internal_names + FAILSAFE_INTERNALS, values))

    def _hold_here(self, odom) -> ReferenceSample:
        """Before any reference arrives: stay where the first odometry was, at rest."""
        if self._hold_reference is None:
            zero = (0.0, 0.0, 0.0)
            yaw = yaw_of_quaternion(*odom.orientation_wxyz)
            self._hold_reference = ReferenceSample(odom.stamp_ns, odom.position_m,
                                                   yaw_quaternion(yaw), zero, zero, zero, zero)
            self.get_logger().info('no reference yet: holding the first odometry position')
        return self._hold_reference

    # -- run-time parameters -----------------------------------------------------------------
    def validate_changes(self, changes):
        merged = {**self.parameter_values(), **changes}
        try:
            make_position_controller(merged, self._where)
        except (ParameterError, ValueError) as exc:
            return str(exc)
        return None

    def apply_changes(self, changes):
        params = self.parameter_values()
        self.pairing.timeout_s = params['input_timeout_s']
        self._next_controller = make_position_controller(params, self._where)
        self.failsafe.config = self._make_failsafe(params).config


def main(args=None) -> int:
    return run_node(PositionControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
