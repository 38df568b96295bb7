"""The PID attitude controller of Kamel et al.'s mav_control_rw (mav_lowlevel_attitude_controller),
the inner loop their paper flew, beside today's PID (fmfc_ros.control.attitude).

Input: desired roll and pitch (rad), desired yaw RATE (rad/s) and collective thrust (N).
Once per odometry sample, with Z-Y-X Euler angles and body rates p, q, r:

    e_roll = roll_d - roll,  e_pitch = pitch_d - pitch
    I_roll += e_roll, I_pitch += e_pitch    (once per call, no dt; |I| <= max_integrator_error)
    a_x = roll_gain e_roll - p_gain p + roll_int_gain I_roll
    a_y = pitch_gain e_pitch - q_gain q + pitch_int_gain I_pitch
    a_z = r_gain (yaw_rate_d - r)

The gains are angular accelerations, so the vehicle's inertia enters only through the
allocation (below). Because the integrator sums errors per call, its effect scales with
the loop rate: the published gains are for the published loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.rotation import euler_zyx
from fmfc_ros.model.samples import AttitudeThrustCommand, MotorSpeedCommand, OdometrySample
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams

MAV_PID_SPECS = (
    Spec('mav_pid.roll_gain', 'float', 'roll angular acceleration per rad of roll error '
         '(rad/s^2 per rad)', '1/s^2', low=0.0, high=1.0e4),
    Spec('mav_pid.pitch_gain', 'float', 'pitch angular acceleration per rad of pitch error '
         '(rad/s^2 per rad)', '1/s^2', low=0.0, high=1.0e4),
    Spec('mav_pid.roll_int_gain', 'float', 'roll angular acceleration per rad of the roll error '
         'summed once per call (rad/s^2 per rad)', '1/s^2', low=0.0, high=1.0e3),
    Spec('mav_pid.pitch_int_gain', 'float', 'pitch angular acceleration per rad of the pitch error '
         'summed once per call (rad/s^2 per rad)', '1/s^2', low=0.0, high=1.0e3),
    Spec('mav_pid.p_gain', 'float', 'roll angular acceleration per rad/s of body rate p '
         '(rad/s^2 per rad/s)', '1/s', low=0.0, high=1.0e3),
    Spec('mav_pid.q_gain', 'float', 'pitch angular acceleration per rad/s of body rate q '
         '(rad/s^2 per rad/s)', '1/s', low=0.0, high=1.0e3),
    Spec('mav_pid.r_gain', 'float', 'yaw angular acceleration per rad/s of yaw-rate error '
         '(rad/s^2 per rad/s)', '1/s', low=0.0, high=1.0e3),
    Spec('mav_pid.max_integrator_error', 'float', 'bound on each summed angle error (rad)',
         'rad', low=0.0, high=100.0),
    Spec('mav_pid.bandwidth_scale', 'float', "the closed loop's bandwidth scaled by this: angle gains x b^2, rate gains x b, integral gains x b^3 (the same damping; 1: the gains as given)", '', low=0.0, low_open=True, high=10.0),
)
#: The power of the bandwidth scale each gain takes (angle b^2, rate b, integral b^3).
BANDWIDTH_POWERS = {'roll_gain': 2, 'pitch_gain': 2, 'roll_int_gain': 3, 'pitch_int_gain': 3,
                    'p_gain': 1, 'q_gain': 1, 'r_gain': 1}

#: The "+" allocation: rows (roll, pitch, yaw, thrust), one column per rotor (front, left,
#: back, right). With K below, K A w^2 gives the body torques and the thrust.
ALLOCATION = np.array([[0.0, 1.0, 0.0, -1.0],
                       [-1.0, 0.0, 1.0, 0.0],
                       [1.0, -1.0, 1.0, -1.0],
                       [1.0, 1.0, 1.0, 1.0]])
#: The spin directions (+1 counter-clockwise) the yaw row assumes: a rotor's drag torque on
#: the body is -direction C_m T (fmfc_ros.control.mixer), so yaw row = -direction.
ALLOCATION_ROTOR_DIRECTIONS = tuple(int(-v) for v in ALLOCATION[2])


@dataclass(frozen=True)
class MavPidGains:
    roll_gain: float
    pitch_gain: float
    roll_int_gain: float
    pitch_int_gain: float
    p_gain: float
    q_gain: float
    r_gain: float
    max_integrator_error: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'MavPidGains':
        v = {name.split('.', 1)[1]: value for name, value in
             read_params(MAV_PID_SPECS, params, where, allow_unknown=True).items()}
        b = v.pop('bandwidth_scale')
        return cls(**{name: value * b ** BANDWIDTH_POWERS[name] if name in BANDWIDTH_POWERS
                      else value for name, value in v.items()})


class MavPidAttitudeController:
    """mav_control_rw's attitude PID and allocation: command + odometry -> rotor speeds.

    Rotor speeds come from the angular acceleration a and thrust T as

        w^2 = A^T (A A^T)^-1 K^-1 diag(J, 1) ([a; T] - [J^-1 (w x J w); 0]),
        K = diag(l kF, l kF, kF kM, kF),

    with the nominal J, arm length l, kF = C_f and kM = C_m; negative w^2 are clipped to
    0, then the square root is limited to the rotor's maximum speed. The published
    controller SUBTRACTS J^-1 (w x J w), i.e. asks for the torque J a - w x J w, whereas
    Euler's equation (J w' = tau - w x J w) needs J a + w x J w. We keep the published
    sign: this is their controller, and the term is negligible near hover.
    """

    name = 'mav_pid'
    #: The command's fields this law uses (the attitude loop checks them, finite).
    command_fields = ('roll_rad', 'pitch_rad', 'yaw_rate_rad_s', 'thrust_n')
    SPECS = MAV_PID_SPECS
    internal_names = ('angular_acceleration_x_rad_s2', 'angular_acceleration_y_rad_s2',
                      'angular_acceleration_z_rad_s2', 'error_roll_rad', 'error_pitch_rad',
                      'error_yaw_rate_rad_s', 'integral_roll_rad', 'integral_pitch_rad')

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        self.gains = MavPidGains.from_params(params, where)
        vehicle = VehicleParams.from_params(params, where)
        plus = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
        positions = vehicle.rotor_positions_m()[:, :2] if vehicle.rotor_count == 4 else None
        if (positions is None or tuple(vehicle.rotor_directions) != ALLOCATION_ROTOR_DIRECTIONS
                or not np.allclose(positions / np.linalg.norm(positions, axis=1)[:, None], plus,
                                   atol=1e-9)
                or len(set(vehicle.rotor_arm_lengths_m)) != 1
                or len(set(vehicle.rotor_thrust_coefficients_n_s2)) != 1
                or len(set(vehicle.rotor_moment_constants_m)) != 1):
            raise ParameterError(
                f'{where}: the rotor configuration vehicle.rotors.* ({vehicle.rotor_count} rotors '
                f'at {[round(a, 4) for a in vehicle.rotor_angles_rad]} rad, directions '
                f'{list(vehicle.rotor_directions)}) does not match mav_pid\'s fixed "+" '
                'allocation, which needs four identical rotors front, left, back, right with '
                f'directions {list(ALLOCATION_ROTOR_DIRECTIONS)} (front and back clockwise); '
                'use the pid attitude controller for other airframes')
        self.vehicle = vehicle
        self.inertia_kg_m2 = tuple(vehicle.inertia_kg_m2)
        l = vehicle.uniform('rotor_arm_lengths_m')
        kf = vehicle.uniform('rotor_thrust_coefficients_n_s2')
        km = vehicle.uniform('rotor_moment_constants_m')
        self.k = np.diag([l * kf, l * kf, kf * km, kf])
        a = ALLOCATION
        to_speed_squared = (a.T @ np.linalg.inv(a @ a.T) @ np.linalg.inv(self.k)
                            @ np.diag([*self.inertia_kg_m2, 1.0]))
        self._rows = [tuple(float(x) for x in row) for row in to_speed_squared]
        self._max_speed = vehicle.max_rotor_speed_rad_s
        self.integral = [0.0, 0.0]
        self.error = [0.0, 0.0, 0.0]
        self.angular_acceleration_rad_s2 = (0.0, 0.0, 0.0)
        self._last_stamp_ns: int | None = None
        self._last_speeds = (0.0, 0.0, 0.0, 0.0)

    def reset(self) -> None:
        self.integral = [0.0, 0.0]
        self._last_stamp_ns = None

    def update(self, odom: OdometrySample, command: AttitudeThrustCommand) -> MotorSpeedCommand:
        """Rotor speeds for ``command`` given the attitude in ``odom``; raises InvalidInputError."""
        q, rates = odom.orientation_wxyz, odom.angular_velocity_body_rad_s   # checked by the loop
        # The integrators count calls: a repeated sample would count twice.
        if self._last_stamp_ns is not None and odom.stamp_ns <= self._last_stamp_ns:
            raise InvalidInputError(f'odometry stamp {odom.stamp_ns} ns is not after the last '
                                    f'one ({self._last_stamp_ns} ns)')
        self._last_stamp_ns = odom.stamp_ns
        roll, pitch, _ = euler_zyx(q[0], q[1], q[2], q[3])
        p, q_rate, r = rates
        g = self.gains
        e_roll, e_pitch = command.roll_rad - roll, command.pitch_rad - pitch
        e_yaw_rate = command.yaw_rate_rad_s - r
        limit = g.max_integrator_error
        self.integral = [max(-limit, min(limit, self.integral[0] + e_roll)),
                         max(-limit, min(limit, self.integral[1] + e_pitch))]
        accel = (g.roll_gain * e_roll - g.p_gain * p + g.roll_int_gain * self.integral[0],
                 g.pitch_gain * e_pitch - g.q_gain * q_rate + g.pitch_int_gain * self.integral[1],
                 g.r_gain * e_yaw_rate)
        self.error = [e_roll, e_pitch, e_yaw_rate]
        self.angular_acceleration_rad_s2 = accel
        if command.thrust_n <= 0.0:
            # No thrust asked (on the ground): rotors stopped, integrators held at zero.
            self.integral = [0.0, 0.0]
            self._last_speeds = (0.0, 0.0, 0.0, 0.0)
            return MotorSpeedCommand(odom.stamp_ns, self._last_speeds)
        speeds = self._speeds(accel, command.thrust_n, (p, q_rate, r))
        self._last_speeds = speeds
        return MotorSpeedCommand(odom.stamp_ns, speeds)

    def rotor_speeds_squared(self, angular_acceleration_rad_s2, thrust_n: float,
                             body_rate_rad_s=(0.0, 0.0, 0.0)) -> list[float]:
        """w^2 (rad^2/s^2) per rotor before clipping, cross term as published."""
        jx, jy, jz = self.inertia_kg_m2
        p, q, r = body_rate_rad_s
        hx, hy, hz = jx * p, jy * q, jz * r            # J w
        u = (angular_acceleration_rad_s2[0] - (q * hz - r * hy) / jx,
             angular_acceleration_rad_s2[1] - (r * hx - p * hz) / jy,
             angular_acceleration_rad_s2[2] - (p * hy - q * hx) / jz,
             thrust_n)
        return [row[0] * u[0] + row[1] * u[1] + row[2] * u[2] + row[3] * u[3]
                for row in self._rows]

    def _speeds(self, accel, thrust_n: float, rates) -> tuple[float, float, float, float]:
        w2 = self.rotor_speeds_squared(accel, thrust_n, rates)
        s0, s1, s2, s3 = (min(math.sqrt(max(v, 0.0)), self._max_speed) for v in w2)
        return (s0, s1, s2, s3)

    def rotor_speeds_rad_s(self, thrust_n: float) -> tuple[float, float, float, float]:
        """Equal rotor speeds for a pure collective thrust (the failsafe's open-loop descent)."""
        return self._speeds((0.0, 0.0, 0.0), thrust_n, (0.0, 0.0, 0.0))

    def hold_command(self, stamp_ns: int) -> MotorSpeedCommand:
        """What to send when an input is refused: the last rotor speeds."""
        return MotorSpeedCommand(stamp_ns, self._last_speeds)

    def internals(self) -> dict[str, float]:
        a, e, i = self.angular_acceleration_rad_s2, self.error, self.integral
        return dict(zip(self.internal_names, (a[0], a[1], a[2], e[0], e[1], e[2], i[0], i[1])))


__all__ = ['ALLOCATION', 'ALLOCATION_ROTOR_DIRECTIONS', 'MAV_PID_SPECS', 'MavPidGains',
           'MavPidAttitudeController']
