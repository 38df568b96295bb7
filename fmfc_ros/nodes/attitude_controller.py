"""attitude_controller: attitude/thrust command + odometry -> rotor speeds.

Subscribes ``command/attitude_thrust`` and ``odometry_sensor1/odometry``; publishes
``command/motor_speed`` (JointState rotor_0..rotor_3, ``velocity`` in rad/s), the
topic RotorS's motor models listen to. Runs once per odometry sample with the command
computed for that sample's stamp, and publishes its internals on
``attitude_controller/state``.

Failsafe (``failsafe.*``, fmfc_ros.control.failsafe): when the command is older than
``failsafe.stale_after_s`` of sim time (the position controller is gone or starved), it
logs one error and flies level, heading held, descending at ``failsafe.descent_rate_m_s``
from the hover thrust of the last commands, closed loop on the measured vertical
velocity, and stops the rotors once landed; when fresh commands return it follows them
again. When its own odometry goes stale it sends, at each control instant of the clock,
equal rotor speeds for the open-loop descent (no attitude feedback is left).
"""
from __future__ import annotations

import math

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState

from fmfc_ros.control.attitude import ATTITUDE_SPECS
from fmfc_ros.control.failsafe import (FAILSAFE_INTERNALS, FAILSAFE_SPECS, DescentFailsafe,
                                       FailsafeConfig)
from fmfc_ros.control.factory import make_attitude_controller, warm_up_attitude_controller
from fmfc_ros.control.position import InvalidInputError, estimate_from_odometry
from fmfc_ros.loop import CONTROL_RATE_SPEC, STAMP_LEAD_SPEC, control_period_ns
from fmfc_ros.nodes.base import FmfcNode, run_node, spec_table
from fmfc_ros.nodes.inputs import StampedPairing
from fmfc_ros.nodes.position_controller import INPUT_TIMEOUT_SPEC
from fmfc_ros.paramfile import ParameterError
from fmfc_ros.samples import AttitudeThrustCommand, MotorSpeedCommand, OdometrySample
from fmfc_ros.vehicle import VEHICLE_SPECS, WORLD_SPECS, VehicleParams, World
from fmfc_ros.wire import (MessageError, attitude_thrust_command, from_time, motor_speed_message,
                           odometry_sample, state_message)

SPECS = {**spec_table(ATTITUDE_SPECS, FAILSAFE_SPECS, (CONTROL_RATE_SPEC, STAMP_LEAD_SPEC,
                                                          INPUT_TIMEOUT_SPEC)),
         **spec_table(VEHICLE_SPECS, prefix='vehicle.'),
         **spec_table(WORLD_SPECS, prefix='world.')}


class AttitudeControllerNode(FmfcNode):
    executable = 'attitude_controller'
    dynamic_parameters = frozenset({s.name for s in ATTITUDE_SPECS + FAILSAFE_SPECS}
                                   | {'input_timeout_s'})

    def __init__(self) -> None:
        super().__init__('attitude_controller', SPECS)
        self._where = f'node {self.get_fully_qualified_name()}'
        params = self.parameter_values()
        self.period_ns = control_period_ns(params, self._where)
        warm_up_attitude_controller(params, self._where)
        self.controller = make_attitude_controller(params, self._where)
        self.command: AttitudeThrustCommand | None = None
        self.failsafe = self._make_failsafe(params)
        self._last_odometry: OdometrySample | None = None
        self._failsafe_stamp_ns = -1
        self.pairing = StampedPairing(self._command_ready, params['input_timeout_s'])
        self.publisher = self.create_publisher(JointState, self.topic('motor_speed'),
                                               self.output_qos())
        self.create_subscription(JointState, self.topic('attitude_thrust'), self._on_command,
                                 self.input_qos())
        self.subscribe_control_odometry(self._on_odometry, self.period_ns)
        self.state_publisher = self.create_publisher(JointState, self.topic('attitude_state'),
                                                     self.output_qos())
        self.create_timer(0.05, self._step, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Staleness is measured in sim time: checked at every tick of /clock.
        self.create_subscription(ClockMessage, '/clock', self._watch_odometry,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.announce_ready_when_inputs_seen([self.topic('odometry'), self.topic('attitude_thrust')])

    def _make_failsafe(self, params) -> DescentFailsafe:
        vehicle = VehicleParams.from_params(params, self._where)
        world = World.from_params(params, self._where)
        return DescentFailsafe(FailsafeConfig.from_params(
            params, self._where, world.gravity_m_s2, vehicle.max_total_thrust_n(),
            world.ground_height_m + vehicle.landing_gear_height_m))

    def _command_stale(self, stamp_ns: int) -> bool:
        return self.failsafe.is_stale(None if self.command is None else self.command.stamp_ns,
                                      stamp_ns)

    def _command_ready(self, stamp_ns: int) -> bool:
        """The command for ``stamp_ns`` is in, or it is stale (no use waiting for it)."""
        return self.command is not None and (self.command.stamp_ns >= stamp_ns
                                             or self._command_stale(stamp_ns))

    def _on_command(self, msg: JointState) -> None:
        try:
            command = attitude_thrust_command(msg)
        except MessageError as exc:
            self.rejections('command-shape', f'attitude/thrust command refused: {exc}')
            return
        ahead = self.stamp_too_far_ahead(command.stamp_ns)
        if ahead:
            self.rejections('command-stamp', f'attitude/thrust command refused: {ahead}')
            return
        if self.command is not None and command.stamp_ns <= self.command.stamp_ns:
            self.rejections('command-stamp', f'attitude/thrust command refused: stamp '
                            f'{command.stamp_ns} ns is not after {self.command.stamp_ns} ns')
            return
        self.command = command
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

    def _watch_odometry(self, tick: ClockMessage | None = None) -> None:
        """At each control instant of the clock: open-loop descent while odometry is stale."""
        now_ns = from_time(tick.clock) if tick is not None else self.get_clock().now().nanoseconds
        now = now_ns // self.period_ns * self.period_ns
        last = self._last_odometry
        if (last is None or not self.failsafe.is_stale(last.stamp_ns, now)
                or now <= self._failsafe_stamp_ns):
            return
        if not self.failsafe.engaged:
            self.failsafe.engage(now, last.position_m[2])
            self.get_logger().error(
                f'odometry stale: none since t = {last.stamp_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: equal rotor speeds for an open-loop descent from the hover thrust '
                f'{self.failsafe.hover_thrust_n:.2f} N')
        self._failsafe_stamp_ns = now
        command = self.failsafe.command(now)
        speeds = (self.controller.mixer.rotor_speeds_rad_s(command.thrust_n, (0.0, 0.0, 0.0))
                  if command.thrust_n > 0.0 else (0.0,) * 4)
        self.publisher.publish(motor_speed_message(MotorSpeedCommand(now, speeds)))
        self._publish_state(now)

    def _step(self) -> None:
        odom, overdue = self.pairing.take()
        if odom is None:
            return
        if self.command is None:
            self.rejections('no-command', 'no attitude/thrust command yet: rotors stay stopped')
            return
        if odom.stamp_ns <= self._failsafe_stamp_ns:
            # The odometry failsafe already commanded this instant; valid odometry is fresh
            # again, so the next instant goes the normal way.
            try:
                estimate_from_odometry(odom)
            except InvalidInputError:
                return
            self._last_odometry = odom
            return
        stale = self._command_stale(odom.stamp_ns)
        if overdue and not stale and odom.stamp_ns - self.command.stamp_ns > 2 * self.period_ns:
            self.rejections('command-late', f'no command for t = {odom.stamp_ns / 1e9:.3f} s '
                            f'within {self.pairing.timeout_s} s: holding the last one')
        command = self._failsafe_command(odom) if stale else self._follow(odom)
        try:
            motors = self.controller.update(odom, command)
        except InvalidInputError as exc:
            self.rejections('input', f'input refused: {exc}; holding the last rotor speeds')
            motors = self.controller.hold_command(odom.stamp_ns)
        else:
            self._last_odometry = odom
        self.publisher.publish(motor_speed_message(motors))
        self._publish_state(odom.stamp_ns)

    def _follow(self, odom: OdometrySample) -> AttitudeThrustCommand:
        if self.failsafe.engaged:
            self.failsafe.release()
            self.get_logger().info(f'attitude/thrust command and odometry fresh at t = '
                                   f'{odom.stamp_ns / 1e9:.3f} s: failsafe off')
        self.failsafe.observe(self.command)
        return self.command

    def _failsafe_command(self, odom: OdometrySample) -> AttitudeThrustCommand:
        """Level, closed-loop descent on this odometry's vertical velocity."""
        try:
            est = estimate_from_odometry(odom)
            vertical_velocity = est.velocity_m_s[2]
            tilt_cos = math.cos(est.roll_rad) * math.cos(est.pitch_rad)
        except InvalidInputError:
            vertical_velocity, tilt_cos = None, 1.0   # open loop; update() refuses it anyway
        if not self.failsafe.engaged:
            self.failsafe.engage(odom.stamp_ns)
            self.get_logger().error(
                f'attitude/thrust command stale: the last is for t = '
                f'{self.command.stamp_ns / 1e9:.3f} s, now t = {odom.stamp_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: level, descending at {self.failsafe.config.descent_rate_m_s:g} m/s '
                f'from the hover thrust {self.failsafe.hover_thrust_n:.2f} N')
        return self.failsafe.command(odom.stamp_ns, vertical_velocity, odom.position_m[2],
                                     tilt_cos)

    def _publish_state(self, stamp_ns: int) -> None:
        values = {**self.controller.internals(), **self.failsafe.internals()}
        self.state_publisher.publish(state_message(
            stamp_ns, self.controller.internal_names + FAILSAFE_INTERNALS, values))

    def validate_changes(self, changes):
        merged = {**self.parameter_values(), **changes}
        try:
            make_attitude_controller(merged, self._where)
        except (ParameterError, ValueError) as exc:
            return str(exc)
        return None

    def apply_changes(self, changes):
        params = self.parameter_values()
        self.pairing.timeout_s = params['input_timeout_s']
        self.failsafe.config = self._make_failsafe(params).config
        integral = self.controller.integral
        self.controller = make_attitude_controller(params, self._where)
        self.controller.integral = list(integral)


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
