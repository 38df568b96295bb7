"""The outer (position) loop: what every position controller shares.

A controller turns odometry and a reference into virtual inputs ``(u_x, u_y, u1)``:
``u_x, u_y`` are horizontal accelerations (m/s^2) and ``u1`` the collective thrust (N).
This base class does the rest, identically for every controller:

- converts odometry (pose in the world, twist in the body frame) to world velocity and
  Z-Y-X angles, and rejects non-finite values or a non-unit quaternion;
- holds the vehicle on the ground, with no thrust, while the reference asks it to stay
  there (below the contact height) and it is there ("ground idle", paper Sec. 5.2);
- maps ``u_x, u_y`` to desired roll and pitch from model (12) for small angles
  (docs/paper.md; eq. (30)'s axes do not match (12)), with the measured yaw psi:
  ``theta_des = (u_x cos psi + u_y sin psi) / g``,
  ``phi_des = (u_x sin psi - u_y cos psi) / g``;
- limits tilt and thrust, and hands the *applied* (saturated) virtual inputs back to the
  controller, which the model-free estimator and the anti-windup need;
- takes the yaw command from the reference, and a yaw-rate command from the heading
  error for an inner loop that follows a yaw rate (mav_pid).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Mapping

from numba import njit

from fmfc_ros.model.rotation import euler_zyx, rotation_matrix, wrap_angle, yaw_of_quaternion
from fmfc_ros.model.scalar import clip
from fmfc_ros.model.samples import AttitudeThrustCommand, OdometrySample, ReferenceSample, seconds
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams, World


class InvalidInputError(ValueError):
    """A message value the controller refuses (non-finite, non-unit quaternion, ...)."""


QUATERNION_NORM_TOLERANCE = 1e-3

LIMIT_SPECS = (
    Spec('limits.max_tilt_rad', 'float', 'largest desired roll or pitch', 'rad',
         low=0.0, low_open=True, high=1.2),
    Spec('limits.thrust_fraction', 'float', 'largest thrust command as a fraction of the '
         "nominal vehicle's sum C_f omega_max^2", '', low=0.0, low_open=True, high=1.0),
    Spec('limits.min_airborne_thrust_fraction', 'float', 'smallest thrust command in the air '
         '(above the ground-idle height), as a fraction of sum C_f omega_max^2: at zero thrust '
         'no rotor can give a torque and the attitude is lost', '', low=0.0, high=0.5),
    Spec('ground_idle_margin_m', 'float', 'height above the contact height within which the '
         'vehicle counts as on the ground', 'm', low=0.0, high=1.0),
    Spec('yaw_rate.gain_1_s', 'float', 'yaw-rate command per rad of heading error, for an inner '
         'loop that takes a yaw rate (mav_pid)', '1/s', low=0.0, high=100.0),
    Spec('yaw_rate.max_rad_s', 'float', 'largest yaw-rate command', 'rad/s',
         low=0.0, low_open=True, high=20.0),
)


@dataclass(frozen=True)
class PositionLoopConfig:
    gravity_m_s2: float
    contact_height_m: float
    control_period_s: float
    max_tilt_rad: float
    max_thrust_n: float
    min_airborne_thrust_n: float
    ground_idle_margin_m: float
    nominal_mass_kg: float
    yaw_rate_gain_1_s: float
    max_yaw_rate_rad_s: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str, vehicle: VehicleParams,
                    world: World, control_period_s: float) -> 'PositionLoopConfig':
        v = read_params(LIMIT_SPECS, params, where, allow_unknown=True)
        return cls(
            gravity_m_s2=world.gravity_m_s2,
            contact_height_m=world.ground_height_m + vehicle.landing_gear_height_m,
            control_period_s=control_period_s,
            max_tilt_rad=v['limits.max_tilt_rad'],
            max_thrust_n=v['limits.thrust_fraction'] * vehicle.max_total_thrust_n(),
            min_airborne_thrust_n=v['limits.min_airborne_thrust_fraction'] * vehicle.max_total_thrust_n(),
            ground_idle_margin_m=v['ground_idle_margin_m'],
            nominal_mass_kg=vehicle.mass_kg,
            yaw_rate_gain_1_s=v['yaw_rate.gain_1_s'],
            max_yaw_rate_rad_s=v['yaw_rate.max_rad_s'],
        )


@dataclass(frozen=True)
class VehicleEstimate:
    """Odometry in the form the laws use: world position and velocity, Z-Y-X angles."""

    stamp_ns: int
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


def check_finite(values, what: str) -> None:
    """``values`` (a sequence) are all finite. A sum is finite only if every term is, so
    valid input costs one C-level sum; only a non-finite sum (or an overflowing one) looks
    at the values one by one."""
    if math.isfinite(sum(values)):
        return
    for v in values:
        if not math.isfinite(v):
            raise InvalidInputError(f'{what} contains a non-finite value: {tuple(values)}')


def check_unit_quaternion(q, what: str) -> None:
    # Written out: the terms in the order sum() adds them.
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InvalidInputError(f'{what} has norm {norm:.6g}, not 1 '
                                f'(tolerance {QUATERNION_NORM_TOLERANCE})')


def estimate_from_odometry(odom: OdometrySample) -> VehicleEstimate:
    """Validate odometry and express its body-frame twist in the world frame."""
    check_finite(odom.position_m, 'odometry position')
    check_finite(odom.orientation_wxyz, 'odometry orientation')
    check_finite(odom.linear_velocity_body_m_s, 'odometry linear velocity')
    check_finite(odom.angular_velocity_body_rad_s, 'odometry angular velocity')
    check_unit_quaternion(odom.orientation_wxyz, 'odometry orientation')
    q = odom.orientation_wxyz
    # As Python floats: numpy scalars round the same but cost several times more per operation.
    r0, r1, r2 = rotation_matrix(q[0], q[1], q[2], q[3]).tolist()
    u, v, w = odom.linear_velocity_body_m_s
    velocity = (r0[0] * u + r0[1] * v + r0[2] * w,
                r1[0] * u + r1[1] * v + r1[2] * w,
                r2[0] * u + r2[1] * v + r2[2] * w)
    roll, pitch, yaw = euler_zyx(q[0], q[1], q[2], q[3])
    return VehicleEstimate(odom.stamp_ns, odom.position_m, velocity, roll, pitch, yaw)


def check_reference(ref: ReferenceSample) -> None:
    for field in ('position_m', 'orientation_wxyz', 'velocity_m_s', 'acceleration_m_s2'):
        check_finite(getattr(ref, field), f'reference {field}')
    check_unit_quaternion(ref.orientation_wxyz, 'reference orientation')


@dataclass(frozen=True)
class AxisErrors:
    """e = x - x_d and e' = v - v_d per axis (Sec. 4.1), and the reference acceleration."""

    error_m: tuple[float, float, float]
    error_rate_m_s: tuple[float, float, float]
    reference_acceleration_m_s2: tuple[float, float, float]


class PositionController(ABC):
    """Template for FiPD, iPD and Fuzzy PID, and the position-controller interface of
    plugins (docs/plugins.md); see the module docstring. A controller is built as
    ``cls(loop, params, where)`` and reads its own parameters, declared in ``SPECS``."""

    name = ''
    #: The controller's own parameters (full names, e.g. ``fipd.kp_scale``).
    SPECS: tuple[Spec, ...] = ()
    #: Names of the values ``internals()`` returns, in order (position_controller/state).
    internal_names: tuple[str, ...] = ()

    def __init__(self, loop: PositionLoopConfig, ground_idle: bool) -> None:
        self.loop = loop
        self.ground_idle = ground_idle
        self._last_stamp_ns: int | None = None
        self.applied = (0.0, 0.0, 0.0)      # u_x, u_y (m/s^2), u1 (N) after saturation
        self.commanded = (0.0, 0.0, 0.0)    # before saturation
        self.idle = False
        self.held_on_ground = False
        self._last_command: AttitudeThrustCommand | None = None

    # -- what a controller implements -------------------------------------------------
    @abstractmethod
    def _virtual_inputs(self, est: VehicleEstimate, errors: AxisErrors,
                        dt_s: float) -> tuple[float, float, float]:
        """(u_x, u_y, u1) before saturation."""

    @abstractmethod
    def _reset_state(self, applied: tuple[float, float, float]) -> None:
        """Forget history, as if the applied inputs had been held in steady flight."""

    @abstractmethod
    def internals(self) -> dict[str, float]:
        """Gains, estimates and virtual inputs of the last step, named by internal_names."""

    # -- the shared loop ------------------------------------------------------------------
    def update(self, odom: OdometrySample, ref: ReferenceSample) -> AttitudeThrustCommand:
        """One control step; raises InvalidInputError (state untouched) for bad input."""
        est = estimate_from_odometry(odom)
        check_reference(ref)
        if self._last_stamp_ns is not None and odom.stamp_ns <= self._last_stamp_ns:
            raise InvalidInputError(f'odometry stamp {odom.stamp_ns} ns is not after the last '
                                    f'one ({self._last_stamp_ns} ns)')
        dt_s = 0.0 if self._last_stamp_ns is None else seconds(odom.stamp_ns - self._last_stamp_ns)
        self._last_stamp_ns = odom.stamp_ns
        yaw_ref = yaw_of_quaternion(*ref.orientation_wxyz)

        #: The reference keeps the vehicle on the ground and it is there (before take-off,
        #: after landing): controllers that thrust there may want to hold their memory.
        self.held_on_ground = self._on_ground_by_request(est, ref)
        if self.ground_idle and self.held_on_ground:
            self.idle = True
            self.commanded = self.applied = (0.0, 0.0, 0.0)
            self._reset_state(self.applied)
            return self._remember(AttitudeThrustCommand(odom.stamp_ns, 0.0, 0.0, yaw_ref, 0.0))
        self.idle = False

        p, p_ref, v, v_ref = est.position_m, ref.position_m, est.velocity_m_s, ref.velocity_m_s
        errors = AxisErrors((p[0] - p_ref[0], p[1] - p_ref[1], p[2] - p_ref[2]),
                            (v[0] - v_ref[0], v[1] - v_ref[1], v[2] - v_ref[2]),
                            ref.acceleration_m_s2)
        u_x, u_y, u1 = self._virtual_inputs(est, errors, dt_s)
        self.commanded = (u_x, u_y, u1)

        roll, pitch, yaw, u_x_applied, u_y_applied = self._attitude(est, u_x, u_y, yaw_ref)
        airborne = est.position_m[2] > self.loop.contact_height_m + self.loop.ground_idle_margin_m
        thrust = _clip(u1, self.loop.min_airborne_thrust_n if airborne else 0.0,
                       self.loop.max_thrust_n)
        self.applied = (u_x_applied, u_y_applied, thrust)
        return self._remember(AttitudeThrustCommand(odom.stamp_ns, roll, pitch, yaw, thrust,
                                                    self._yaw_rate(est.yaw_rad, yaw_ref, ref)))

    def _attitude(self, est: VehicleEstimate, u_x: float, u_y: float,
                  yaw_ref_rad: float) -> tuple[float, float, float, float, float]:
        """(roll, pitch, yaw) to command for the horizontal accelerations, within the tilt
        limit, and the (u_x, u_y) they apply: model (12) for small angles with the measured
        yaw (module docstring), the reference's yaw. A controller that computes its desired
        attitude itself (lee) overrides this."""
        roll, pitch, u_x_applied, u_y_applied = tilt_command(
            float(u_x), float(u_y), est.yaw_rad, self.loop.gravity_m_s2, self.loop.max_tilt_rad)
        return roll, pitch, yaw_ref_rad, u_x_applied, u_y_applied

    def _yaw_rate(self, yaw_rad: float, yaw_ref_rad: float, ref: ReferenceSample) -> float:
        """The yaw rate for an inner loop that takes one (mav_pid): the reference's rate plus
        ``yaw_rate.gain_1_s`` times the heading error, within +-``yaw_rate.max_rad_s``, as
        Kamel et al.'s MPC commands it (K_yaw 1.8 /s, 90 deg/s for the Hummingbird)."""
        return yaw_rate_command(self.loop.yaw_rate_gain_1_s, yaw_ref_rad, yaw_rad,
                                float(ref.angular_velocity_rad_s[2]), self.loop.max_yaw_rate_rad_s)

    def _on_ground_by_request(self, est: VehicleEstimate, ref: ReferenceSample) -> bool:
        contact = self.loop.contact_height_m
        return (ref.position_m[2] < contact
                and est.position_m[2] < contact + self.loop.ground_idle_margin_m)

    def _remember(self, command: AttitudeThrustCommand) -> AttitudeThrustCommand:
        self._last_command = command
        return command

    @property
    def last_command(self) -> AttitudeThrustCommand | None:
        return self._last_command

    def idle_command(self, stamp_ns: int, yaw_rad: float) -> AttitudeThrustCommand:
        """On the ground with nothing to fly to: level, heading held, no thrust; the
        controller's history is reset as in ground idle."""
        self.idle = True
        self.commanded = self.applied = (0.0, 0.0, 0.0)
        self._reset_state(self.applied)
        return self._remember(AttitudeThrustCommand(stamp_ns, 0.0, 0.0, yaw_rad, 0.0))

    def safe_command(self, stamp_ns: int) -> AttitudeThrustCommand:
        """What to send when an input is refused: level, heading and thrust held."""
        last = self._last_command
        if last is None:
            return AttitudeThrustCommand(stamp_ns, 0.0, 0.0, 0.0, 0.0)
        return AttitudeThrustCommand(stamp_ns, 0.0, 0.0, last.yaw_rad, last.thrust_n)

    def start_from(self, previous: 'PositionController') -> None:
        """Bumpless transfer: continue from another controller's last applied inputs."""
        self._last_stamp_ns = previous._last_stamp_ns
        self._last_command = previous._last_command
        self.applied = previous.applied
        self.commanded = previous.applied
        self.idle = previous.idle
        self._reset_state(previous.applied)

    def resume_from(self, command: AttitudeThrustCommand) -> None:
        """Bumpless return from a failsafe that last sent ``command`` (level, thrust T):
        continue as if (0, 0, T) had been applied in steady flight."""
        self._last_command = command
        self.applied = self.commanded = (0.0, 0.0, command.thrust_n)
        self.idle = False
        self._reset_state(self.applied)

    def common_internals(self) -> dict[str, float]:
        ux, uy, u1 = self.applied
        cx, cy, c1 = self.commanded
        return {'u_x': cx, 'u_y': cy, 'u1': c1, 'u_x_applied': ux, 'u_y_applied': uy,
                'u1_applied': u1, 'idle': float(self.idle)}


COMMON_INTERNALS = ('u_x', 'u_y', 'u1', 'u_x_applied', 'u_y_applied', 'u1_applied', 'idle')


_clip = clip


@njit(cache=True)
def tilt_command(u_x, u_y, yaw_rad, gravity_m_s2, max_tilt_rad):
    """(roll, pitch) for the horizontal accelerations (u_x, u_y) with the measured yaw, within
    the tilt limit (model (12) for small angles), and the (u_x, u_y) they apply."""
    g = gravity_m_s2
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    pitch_wanted, roll_wanted = (u_x * c + u_y * s) / g, (u_x * s - u_y * c) / g
    pitch = clip(pitch_wanted, -max_tilt_rad, max_tilt_rad)
    roll = clip(roll_wanted, -max_tilt_rad, max_tilt_rad)
    # The inputs actually applied: unclipped, the commanded ones exactly, so that
    # `applied != commanded` means a limit acted and never the rounding of the yaw
    # round trip (anti-windup decides on it: docs/control.md); clipped, from the
    # limited angles (the inverse of the map above).
    if pitch == pitch_wanted and roll == roll_wanted:
        return roll, pitch, u_x, u_y
    return roll, pitch, g * (pitch * c + roll * s), g * (pitch * s - roll * c)


@njit(cache=True)
def yaw_rate_command(gain_1_s, yaw_ref_rad, yaw_rad, reference_rate_rad_s, max_rate_rad_s):
    """The reference's yaw rate plus gain times the heading error, within +-max."""
    rate = gain_1_s * wrap_angle(yaw_ref_rad - yaw_rad) + reference_rate_rad_s
    return clip(rate, -max_rate_rad_s, max_rate_rad_s)
