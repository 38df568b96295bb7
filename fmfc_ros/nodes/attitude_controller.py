"""attitude_controller: attitude/thrust command + odometry -> rotor speeds.

Subscribes ``command/attitude_thrust`` and ``odometry_sensor1/odometry``; publishes
``command/motor_speed`` (JointState rotor_0..rotor_3, ``velocity`` in rad/s), the
topic RotorS's motor models listen to. Runs once per odometry sample with the command
computed for that sample's stamp.
"""
from __future__ import annotations

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from fmfc_ros.control.attitude import ATTITUDE_SPECS
from fmfc_ros.control.factory import make_attitude_controller, warm_up_attitude_controller
from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.loop import CONTROL_RATE_SPEC, control_period_ns
from fmfc_ros.nodes.base import FmfcNode, run_node, spec_table
from fmfc_ros.nodes.inputs import StampedPairing
from fmfc_ros.nodes.position_controller import INPUT_TIMEOUT_SPEC
from fmfc_ros.paramfile import ParameterError
from fmfc_ros.samples import AttitudeThrustCommand
from fmfc_ros.vehicle import VEHICLE_SPECS, WORLD_SPECS
from fmfc_ros.wire import (MessageError, attitude_thrust_command, from_time, motor_speed_message,
                           odometry_sample)

SPECS = {**spec_table(ATTITUDE_SPECS, (CONTROL_RATE_SPEC, INPUT_TIMEOUT_SPEC)),
         **spec_table(VEHICLE_SPECS, prefix='vehicle.'),
         **spec_table(WORLD_SPECS, prefix='world.')}


class AttitudeControllerNode(FmfcNode):
    executable = 'attitude_controller'
    dynamic_parameters = frozenset({s.name for s in ATTITUDE_SPECS} | {'input_timeout_s'})

    def __init__(self) -> None:
        super().__init__('attitude_controller', SPECS)
        self._where = f'node {self.get_fully_qualified_name()}'
        params = self.parameter_values()
        self.period_ns = control_period_ns(params, self._where)
        warm_up_attitude_controller(params, self._where)
        self.controller = make_attitude_controller(params, self._where)
        self.command: AttitudeThrustCommand | None = None
        self.pairing = StampedPairing(self._command_ready, params['input_timeout_s'])
        self.publisher = self.create_publisher(JointState, self.topic('motor_speed'),
                                               self.output_qos())
        self.create_subscription(JointState, self.topic('attitude_thrust'), self._on_command,
                                 self.input_qos())
        self.create_subscription(Odometry, self.topic('odometry'), self._on_odometry,
                                 self.input_qos())
        self.create_timer(0.05, self._step, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.announce_ready_when_inputs_seen([self.topic('odometry'), self.topic('attitude_thrust')])

    def _command_ready(self, stamp_ns: int) -> bool:
        return self.command is not None and self.command.stamp_ns >= stamp_ns

    def _on_command(self, msg: JointState) -> None:
        try:
            command = attitude_thrust_command(msg)
        except MessageError as exc:
            self.rejections('command-shape', f'attitude/thrust command refused: {exc}')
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
        reason = self.pairing.offer(odometry_sample(msg))
        if reason:
            self.rejections('odometry-stamp', f'odometry refused: {reason}')
            return
        self._step()

    def _step(self) -> None:
        odom, overdue = self.pairing.take()
        if odom is None:
            return
        if self.command is None:
            self.rejections('no-command', 'no attitude/thrust command yet: rotors stay stopped')
            return
        if overdue:
            self.rejections('command-late', f'no command for t = {odom.stamp_ns / 1e9:.3f} s '
                            f'within {self.pairing.timeout_s} s: holding the last one')
        try:
            motors = self.controller.update(odom, self.command)
        except InvalidInputError as exc:
            self.rejections('input', f'input refused: {exc}; holding the last rotor speeds')
            motors = self.controller.hold_command(odom.stamp_ns)
        self.publisher.publish(motor_speed_message(motors))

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
        integral = self.controller.integral
        self.controller = make_attitude_controller(params, self._where)
        self.controller.integral = list(integral)


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
