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
from numba import njit

from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.rotation import euler_zyx
from fmfc_ros.model.scalar import py_max, py_min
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


@njit(cache=True)
def speeds_squared_into(rows, inertia, a0, a1, a2, thrust_n, p, q, r, out):
    """w^2 (rad^2/s^2) per rotor before clipping, cross term as published."""
    jx, jy, jz = inertia[0], inertia[1], inertia[2]
    hx, hy, hz = jx * p, jy * q, jz * r            # J w
    u0 = a0 - (q * hz - r * hy) / jx
    u1 = a1 - (r * hx - p * hz) / jy
    u2 = a2 - (p * hy - q * hx) / jz
    for i in range(4):
        out[i] = rows[i, 0] * u0 + rows[i, 1] * u1 + rows[i, 2] * u2 + rows[i, 3] * thrust_n


@njit(cache=True)
def allocation_speeds(rows, inertia, max_speed, a0, a1, a2, thrust_n, p, q, r, speeds):
    """Rotor speeds for angular acceleration (a0, a1, a2) and thrust: w^2 clipped at 0, the
    square root limited to the rotor's maximum speed."""
    speeds_squared_into(rows, inertia, a0, a1, a2, thrust_n, p, q, r, speeds)
    for i in range(4):
        speeds[i] = py_min(math.sqrt(py_max(speeds[i], 0.0)), max_speed)


@njit(cache=True)
def mav_pid_law(gains, rows, inertia, max_speed, integral, qw, qx, qy, qz, p, q, r, roll_des,
                pitch_des, yaw_rate_des, thrust_n, speeds):
    """One step of mav_control_rw's attitude PID and allocation: rotor speeds into
    ``speeds``, the two integrators in ``integral`` in place; returns the angular
    acceleration and the errors. ``gains``: roll, pitch, roll integral, pitch integral,
    p, q and r gains, the integrator limit. The Python loop and the compiled loop
    (``fmfc_ros.engine.compiled``) both call this."""
    roll, pitch, _ = euler_zyx(qw, qx, qy, qz)
    e_roll, e_pitch = roll_des - roll, pitch_des - pitch
    e_yaw_rate = yaw_rate_des - r
    limit = gains[7]
    i0 = py_max(-limit, py_min(limit, integral[0] + e_roll))
    i1 = py_max(-limit, py_min(limit, integral[1] + e_pitch))
    integral[0], integral[1] = i0, i1
    a0 = gains[0] * e_roll - gains[4] * p + gains[2] * i0
    a1 = gains[1] * e_pitch - gains[5] * q + gains[3] * i1
    a2 = gains[6] * e_yaw_rate
    if thrust_n <= 0.0:
        # No thrust asked (on the ground): rotors stopped, integrators held at zero.
        integral[0] = 0.0
        integral[1] = 0.0
        speeds[:] = 0.0
    else:
        allocation_speeds(rows, inertia, max_speed, a0, a1, a2, thrust_n, p, q, r, speeds)
    return a0, a1, a2, e_roll, e_pitch, e_yaw_rate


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
        self._rows_array = np.ascontiguousarray(to_speed_squared, dtype=np.float64)
        self._inertia_array = np.array(self.inertia_kg_m2, dtype=np.float64)
        self._max_speed = float(vehicle.max_rotor_speed_rad_s)
        g = self.gains
        self._gain_vector = np.array([g.roll_gain, g.pitch_gain, g.roll_int_gain,
                                      g.pitch_int_gain, g.p_gain, g.q_gain, g.r_gain,
                                      g.max_integrator_error], dtype=np.float64)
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
        integral = np.array(self.integral, dtype=np.float64)
        speeds = np.empty(4)
        a0, a1, a2, e_roll, e_pitch, e_yaw_rate = mav_pid_law(
            self._gain_vector, self._rows_array, self._inertia_array, self._max_speed, integral,
            q[0], q[1], q[2], q[3], rates[0], rates[1], rates[2], command.roll_rad,
            command.pitch_rad, command.yaw_rate_rad_s, command.thrust_n, speeds)
        self.integral = integral.tolist()
        self.error = [e_roll, e_pitch, e_yaw_rate]
        self.angular_acceleration_rad_s2 = (a0, a1, a2)
        self._last_speeds = ((0.0, 0.0, 0.0, 0.0) if command.thrust_n <= 0.0
                             else tuple(speeds.tolist()))
        return MotorSpeedCommand(odom.stamp_ns, self._last_speeds)

    def rotor_speeds_squared(self, angular_acceleration_rad_s2, thrust_n: float,
                             body_rate_rad_s=(0.0, 0.0, 0.0)) -> list[float]:
        """w^2 (rad^2/s^2) per rotor before clipping, cross term as published."""
        a, w = angular_acceleration_rad_s2, body_rate_rad_s
        out = np.empty(4)
        speeds_squared_into(self._rows_array, self._inertia_array, float(a[0]), float(a[1]),
                            float(a[2]), float(thrust_n), float(w[0]), float(w[1]), float(w[2]),
                            out)
        return out.tolist()

    def rotor_speeds_rad_s(self, thrust_n: float) -> tuple[float, float, float, float]:
        """Equal rotor speeds for a pure collective thrust (the failsafe's open-loop descent)."""
        speeds = np.empty(4)
        allocation_speeds(self._rows_array, self._inertia_array, self._max_speed, 0.0, 0.0, 0.0,
                          float(thrust_n), 0.0, 0.0, 0.0, speeds)
        s0, s1, s2, s3 = speeds.tolist()
        return (s0, s1, s2, s3)

    def hold_command(self, stamp_ns: int) -> MotorSpeedCommand:
        """What to send when an input is refused: the last rotor speeds."""
        return MotorSpeedCommand(stamp_ns, self._last_speeds)

    def internals(self) -> dict[str, float]:
        a, e, i = self.angular_acceleration_rad_s2, self.error, self.integral
        return dict(zip(self.internal_names, (a[0], a[1], a[2], e[0], e[1], e[2], i[0], i[1])))


__all__ = ['ALLOCATION', 'ALLOCATION_ROTOR_DIRECTIONS', 'MAV_PID_SPECS', 'MavPidGains',
           'MavPidAttitudeController', 'mav_pid_law']
