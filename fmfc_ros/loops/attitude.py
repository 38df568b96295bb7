"""The attitude loop: the attitude controller and its supervision at each odometry sample
and each control instant of the clock (the attitude_controller node and the engine).

- It runs once per odometry sample with the attitude/thrust command for that sample's
  stamp, or, when that one is not in (real time: the position controller is a period
  late), the last one it has, held.
- A command older than ``failsafe.stale_after_s`` of sim time (the position controller is
  gone or starved): level, heading held, a closed-loop descent on the measured vertical
  velocity from the hover thrust of the last commands, rotors stopped once landed; fresh
  commands end it.
- Its own odometry stale (judged at each control instant of the clock, ``tick``): equal
  rotor speeds for the open-loop descent, since no attitude feedback is left.
- Refused odometry: the last rotor speeds, held, counted.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from fmfc_ros.control.factory import make_attitude_controller
from fmfc_ros.control.failsafe import FAILSAFE_INTERNALS, FAILSAFE_SPECS, DescentFailsafe, FailsafeConfig
from fmfc_ros.control.position import (InvalidInputError, check_finite, check_unit_quaternion,
                                       estimate_from_odometry)
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.loops.events import EventLog
from fmfc_ros.model.samples import AttitudeThrustCommand, MotorSpeedCommand, OdometrySample
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import read_params
from fmfc_ros.model.vehicle import VehicleParams, World

ATTITUDE_LOOP_SPECS = FAILSAFE_SPECS
#: The command's fields a law that does not say which it uses is checked on.
ALL_COMMAND_FIELDS = ('roll_rad', 'pitch_rad', 'yaw_rad', 'thrust_n', 'yaw_rate_rad_s')


def check_attitude_inputs(odom: OdometrySample, command: AttitudeThrustCommand,
                          fields: tuple[str, ...]) -> None:
    """What every attitude law needs of its inputs, checked once for all of them: the
    odometry's orientation (finite, unit) and body rates (finite), and the command's
    ``fields`` (finite; the law's ``command_fields``). Raises InvalidInputError."""
    check_finite(odom.orientation_wxyz, 'odometry orientation')
    check_finite(odom.angular_velocity_body_rad_s, 'odometry angular velocity')
    check_unit_quaternion(odom.orientation_wxyz, 'odometry orientation')
    check_finite(tuple(getattr(command, f) for f in fields), 'attitude/thrust command')


class AttitudeLoop:
    """One attitude controller and its supervision; see the module docstring."""

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        self.where = where
        read_params(ATTITUDE_LOOP_SPECS, params, where, allow_unknown=True)
        self.period_ns = control_period_ns(params, where)
        self.rotor_count = VehicleParams.from_params(params, where).rotor_count
        self.controller = self._make_controller(params)
        self.failsafe = DescentFailsafe(self._failsafe_config(params))
        self.command: AttitudeThrustCommand | None = None
        self.events = EventLog()
        self._last_odometry: OdometrySample | None = None
        self._failsafe_stamp_ns = -1

    def _make_controller(self, params: Mapping[str, Any]):
        """The controller ``params`` select, refused (ParameterError) unless it gives one
        rotor speed per rotor of the vehicle: a law written for another airframe never
        sends a command of the wrong length."""
        controller = make_attitude_controller(params, self.where)
        given = len(controller.rotor_speeds_rad_s(0.0))
        if given != self.rotor_count:
            raise ParameterError(
                f'{self.where}: attitude controller {params.get("controller_type")!r} gives '
                f'{given} rotor speeds; the vehicle ({params.get("vehicle_name")!r}, '
                f'vehicle.rotors.*) has {self.rotor_count} rotors')
        return controller

    def _failsafe_config(self, params: Mapping[str, Any]) -> FailsafeConfig:
        vehicle = VehicleParams.from_params(params, self.where)
        world = World.from_params(params, self.where)
        return FailsafeConfig.from_params(params, self.where, world.gravity_m_s2,
                                          vehicle.max_total_thrust_n(),
                                          world.ground_height_m + vehicle.landing_gear_height_m)

    def reconfigure(self, params: Mapping[str, Any]) -> None:
        """Run-time parameters: new gains (or controller) at once, keeping the integrators
        where both controllers have the same ones. Raises, changing nothing, if invalid."""
        if VehicleParams.from_params(params, self.where).rotor_count != self.rotor_count:
            raise ParameterError(f'{self.where}: the rotor count is fixed while running '
                                 f'({self.rotor_count} rotors)')
        controller = self._make_controller(params)
        config = self._failsafe_config(params)
        if type(controller) is type(self.controller):
            controller.integral = list(self.controller.integral)
        self.controller = controller
        self.failsafe.config = config

    # -- inputs --------------------------------------------------------------------------
    def take_command(self, command: AttitudeThrustCommand) -> str | None:
        """Accept a new command; returns why it is refused (not newer), or None."""
        if self.command is not None and command.stamp_ns <= self.command.stamp_ns:
            return f'stamp {command.stamp_ns} ns is not after {self.command.stamp_ns} ns'
        self.command = command
        return None

    def _command_stale(self, stamp_ns: int) -> bool:
        return self.failsafe.is_stale(None if self.command is None else self.command.stamp_ns,
                                      stamp_ns)

    def command_ready(self, stamp_ns: int) -> bool:
        """The command for ``stamp_ns`` is in, or it is stale (no use waiting for it)."""
        return self.command is not None and (self.command.stamp_ns >= stamp_ns
                                             or self._command_stale(stamp_ns))

    # -- the steps -----------------------------------------------------------------------
    def step(self, odom: OdometrySample, overdue: bool = False) -> MotorSpeedCommand | None:
        """Rotor speeds for this odometry sample; None before the first command (rotors
        stay stopped) and for an instant the odometry failsafe already commanded."""
        if self.command is None:
            self.events.warning('no attitude/thrust command yet: rotors stay stopped', 'no-command')
            return None
        if odom.stamp_ns <= self._failsafe_stamp_ns:
            # The odometry failsafe commanded this instant; valid odometry is fresh again,
            # so the next instant goes the normal way.
            try:
                estimate_from_odometry(odom)
            except InvalidInputError:
                return None
            self._last_odometry = odom
            return None
        stale = self._command_stale(odom.stamp_ns)
        if overdue and not stale and odom.stamp_ns - self.command.stamp_ns > 2 * self.period_ns:
            self.events.warning(f'no command for t = {odom.stamp_ns / 1e9:.3f} s in time: holding '
                                'the last one', 'command-late')
        command = self._failsafe_command(odom) if stale else self._follow(odom)
        try:
            check_attitude_inputs(odom, command, getattr(self.controller, 'command_fields',
                                                         ALL_COMMAND_FIELDS))
            motors = self.controller.update(odom, command)
        except InvalidInputError as exc:
            self.events.refuse(f'input refused: {exc}; holding the last rotor speeds', 'input')
            return self.controller.hold_command(odom.stamp_ns)
        self._last_odometry = odom
        return motors

    def _follow(self, odom: OdometrySample) -> AttitudeThrustCommand:
        if self.failsafe.engaged:
            self.failsafe.release()
            self.events.info(f'attitude/thrust command and odometry fresh at t = '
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
            self.events.error(
                f'attitude/thrust command stale: the last is for t = '
                f'{self.command.stamp_ns / 1e9:.3f} s, now t = {odom.stamp_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: level, descending at {self.failsafe.config.descent_rate_m_s:g} m/s '
                f'from the hover thrust {self.failsafe.hover_thrust_n:.2f} N')
        return self.failsafe.command(odom.stamp_ns, vertical_velocity, odom.position_m[2],
                                     tilt_cos)

    def tick(self, now_ns: int) -> MotorSpeedCommand | None:
        """At a control instant of the clock: equal rotor speeds for the open-loop descent
        while this loop's own odometry is stale (None otherwise)."""
        now = now_ns // self.period_ns * self.period_ns
        last = self._last_odometry
        if (last is None or not self.failsafe.is_stale(last.stamp_ns, now)
                or now <= self._failsafe_stamp_ns):
            return None
        if not self.failsafe.engaged:
            self.failsafe.engage(now, last.position_m[2])
            self.events.error(
                f'odometry stale: none since t = {last.stamp_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: equal rotor speeds for an open-loop descent from the hover thrust '
                f'{self.failsafe.hover_thrust_n:.2f} N')
        self._failsafe_stamp_ns = now
        thrust = self.failsafe.command(now).thrust_n
        speeds = self.controller.rotor_speeds_rad_s(thrust) if thrust > 0.0 else (0.0,) * self.rotor_count
        return MotorSpeedCommand(now, speeds)

    # -- what it reports ------------------------------------------------------------------
    @property
    def state_names(self) -> tuple[str, ...]:
        return self.controller.internal_names + FAILSAFE_INTERNALS

    def state_values(self) -> dict[str, float]:
        return {**self.controller.internals(), **self.failsafe.internals()}
