"""RotorS's Lee position controller (rotors_control's lee_position_controller): the geometric
tracking law of Lee, Leok and McClamroch ("Geometric tracking control of a quadrotor UAV on
SE(3)", CDC 2010) as RotorS applies it, written here from its equations.

RotorS runs it as one node from odometry and reference to rotor speeds. Here it is cut at
the graph's attitude/thrust command, where the paper's controllers are cut too, so that it
swaps with them stage by stage and every tool (failsafes, bags, replay, Foxglove, the
tables) sees the same topics: a position controller ``lee`` sends the desired attitude and
the thrust, an attitude controller ``lee`` turns them into rotor speeds. The cut loses
nothing: the only quantities the attitude law needs from the outer one are R_des (sent as
its Z-Y-X angles, exact away from pitch +-90 deg), the thrust and the yaw rate.

Position stage (world ENU, e = p - p_d, e' = v - v_d, m the nominal mass):

    f      = a_d + g e3 - (K_x e + K_v e') / m        (the specific force wanted; RotorS's
                                                       "acceleration" is -f)
    T      = m f . (R e3)                             (projected on the CURRENT body z axis)
    b3_d   = f / |f|,  b1_c = (cos psi_d, sin psi_d, 0)
    b2_d   = (b3_d x b1_c) / |b3_d x b1_c|,  b1_d = b2_d x b3_d,  R_d = [b1_d b2_d b3_d]

and the command carries R_d's roll, pitch and yaw (the yaw is R_d's, which differs from
psi_d by second-order terms when the vehicle tilts off the heading's axes), T and the
reference's yaw rate.

Attitude stage (body FLU, w the measured body rate, J the nominal diagonal inertia):

    e_R = 1/2 vee(R_d^T R - R^T R_d)
    e_w = w - R^T R_d w_d,  w_d = (0, 0, yaw rate)
    a   = -(K_R / J) e_R - (K_w / J) e_w               (per axis: RotorS's gains "normalised
                                                       by the inertia")
    tau = J a,  then the package's mixer for the rotor speeds.

RotorS adds w x w to ``a``, which is identically zero (it neither adds the gyroscopic
w x J w of Euler's equation): it is left out. RotorS's e_w uses R_d^T R w_d where the
paper has R^T R_d w_d; the two agree when R = R_d and differ at second order otherwise:
the paper's is used. RotorS maps (J a, T) to rotor speeds with the allocation's
pseudo-inverse and only clips negative speeds squared; the mixer here inverts the same
allocation and keeps the torques when a rotor would leave its range (docs/control.md).
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from fmfc_ros.control.attitude import MIXER_SPEC
from fmfc_ros.control.mixer import Mixer
from fmfc_ros.control.position import (COMMON_INTERNALS, AxisErrors, PositionController,
                                       PositionLoopConfig, VehicleEstimate)
from fmfc_ros.model.rotation import (euler_zyx_of_matrix, matrix_from_euler_zyx,
                                     rotation_matrix)
from fmfc_ros.model.samples import AttitudeThrustCommand, MotorSpeedCommand, OdometrySample
from fmfc_ros.model.vehicle import VehicleParams
from fmfc_ros.params.spec import Spec, read_params

AXES = ('x', 'y', 'z')


def _gains(name: str, description: str, unit: str, high: float) -> Spec:
    return Spec(name, 'float[]', description + ' (x, y, z)', unit, low=0.0, high=high, length=3)


LEE_POSITION_SPECS = (
    _gains('lee.position_gain', 'K_x: force per metre of position error (RotorS position_gain)',
           'N/m', 1.0e3),
    _gains('lee.velocity_gain', 'K_v: force per m/s of velocity error (RotorS velocity_gain)',
           'N s/m', 1.0e3),
    Spec('lee.ground_idle', 'bool', 'no thrust while the reference asks to stay on the ground'),
    Spec('lee.transfer_time_constant_s', 'float', 'after a swap to lee or a failsafe\'s end, '
         'the difference between the last command sent and the law\'s own (roll, pitch, '
         'thrust) fades out with this time constant (bumpless transfer; not in RotorS)', 's',
         low=0.0, low_open=True, high=10.0),
)

LEE_ATTITUDE_SPECS = (
    _gains('lee.attitude_gain', 'K_R: torque per unit of the rotation error e_R (RotorS '
           'attitude_gain; divided by the inertia, it is the angular acceleration per unit)',
           'N m/rad', 100.0),
    _gains('lee.angular_rate_gain', 'K_w: torque per rad/s of body-rate error (RotorS '
           'angular_rate_gain, divided by the inertia likewise)', 'N m s/rad', 100.0),
    MIXER_SPEC,
)

def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


#: Below this |f| (m/s^2) no direction of thrust is asked for: b3_d stays vertical.
_MIN_SPECIFIC_FORCE_M_S2 = 1e-9


def desired_rotation(force, yaw_rad: float) -> list[list[float]]:
    """R_d (rows) whose z axis is along the specific force ``force`` (world) and whose x axis
    is the heading ``yaw_rad``'s, projected on the plane normal to it (Lee et al.)."""
    fx, fy, fz = force
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if norm < _MIN_SPECIFIC_FORCE_M_S2:
        b3 = (0.0, 0.0, 1.0)
    else:
        b3 = (fx / norm, fy / norm, fz / norm)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    # b2 = b3 x b1_c with b1_c = (c, s, 0)
    b2 = (-b3[2] * s, b3[2] * c, b3[0] * s - b3[1] * c)
    n2 = math.sqrt(b2[0] * b2[0] + b2[1] * b2[1] + b2[2] * b2[2])
    if n2 < 1e-12:            # thrust along the heading: horizontal, never asked in flight
        b2 = (-s, c, 0.0)
    else:
        b2 = (b2[0] / n2, b2[1] / n2, b2[2] / n2)
    b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0] - b2[0] * b3[2],
          b2[0] * b3[1] - b2[1] * b3[0])
    return [[b1[0], b2[0], b3[0]], [b1[1], b2[1], b3[1]], [b1[2], b2[2], b3[2]]]


class LeePositionController(PositionController):
    """The position stage of RotorS's Lee controller; see the module docstring.

    It computes the whole desired attitude itself, so it overrides the base's small-angle
    map (``_attitude``); the tilt and thrust limits, ground idle, input checks and swaps
    are the base's. ``applied`` and ``commanded`` hold the (u_x, u_y) that the base's map
    turns into the angles sent (after and before the tilt limit), so that a successor
    (FiPD's estimator) continues from what this one really asked of the plant."""

    name = 'lee'
    SPECS = LEE_POSITION_SPECS
    #: The inner loop it is designed for: ``fmfc simulate --controller lee`` selects it
    #: unless the run names an attitude controller (fmfc_ros/graph/run_spec.py).
    paired_attitude_controller = 'lee'
    internal_names = (tuple(f'{q}_{a}' for q in ('kp', 'kd', 'f_des') for a in AXES)
                      + ('transfer_roll', 'transfer_pitch', 'transfer_thrust') + COMMON_INTERNALS)

    def __init__(self, loop: PositionLoopConfig, params: Mapping[str, Any], where: str) -> None:
        values = read_params(LEE_POSITION_SPECS, params, where, allow_unknown=True)
        super().__init__(loop, values['lee.ground_idle'])
        self.mass_kg = loop.nominal_mass_kg
        self.position_gain = tuple(values['lee.position_gain'])
        self.velocity_gain = tuple(values['lee.velocity_gain'])
        self.force = (0.0, 0.0, loop.gravity_m_s2)   # f of the last step (m/s^2, world)
        self.transfer_time_constant_s = values['lee.transfer_time_constant_s']
        #: (roll rad, pitch rad, thrust N) added to the law's, fading out after a swap.
        self.transfer = [0.0, 0.0, 0.0]
        self._transfer_pending = False

    def start_from(self, previous: PositionController) -> None:
        """Bumpless transfer. The law has no state to set, so the first command is the
        last one sent and the difference to the law's fades out (``transfer``); without
        it FiPD -> lee at t = 18 s on the square stepped the thrust by 0.13 N and the roll
        by 0.06 rad at once (0.75 N over the lee attitude controller)."""
        super().start_from(previous)
        self._arm_transfer()

    def resume_from(self, command: AttitudeThrustCommand) -> None:
        """Bumpless return from a failsafe: as after a swap, from its last command."""
        super().resume_from(command)
        self._arm_transfer()

    def _arm_transfer(self) -> None:
        last = self._last_command
        self._transfer_pending = not self.idle and last is not None and last.thrust_n > 0.0

    def _virtual_inputs(self, est: VehicleEstimate, errors: AxisErrors, dt_s: float):
        m, g = self.mass_kg, self.loop.gravity_m_s2
        e, de, a_d = errors.error_m, errors.error_rate_m_s, errors.reference_acceleration_m_s2
        kx, kv = self.position_gain, self.velocity_gain
        f = [a_d[k] - (kx[k] * e[k] + kv[k] * de[k]) / m for k in range(3)]
        f[2] += g
        self.force = (f[0], f[1], f[2])
        # The body z axis R e3, from the measured Z-Y-X angles.
        cr, sr = math.cos(est.roll_rad), math.sin(est.roll_rad)
        cp, sp = math.cos(est.pitch_rad), math.sin(est.pitch_rad)
        cy, sy = math.cos(est.yaw_rad), math.sin(est.yaw_rad)
        body_z = (cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr)
        thrust = m * (f[0] * body_z[0] + f[1] * body_z[1] + f[2] * body_z[2])
        if self._transfer_pending:
            self.transfer[2] = self._last_command.thrust_n - thrust
        elif self.transfer != [0.0, 0.0, 0.0]:
            decay = math.exp(-dt_s / self.transfer_time_constant_s)
            self.transfer = [x * decay if abs(x * decay) > 1e-12 else 0.0 for x in self.transfer]
        return f[0], f[1], thrust + self.transfer[2]

    def _attitude(self, est: VehicleEstimate, u_x: float, u_y: float, yaw_ref_rad: float):
        roll_law, pitch_law, yaw = euler_zyx_of_matrix(desired_rotation(self.force, yaw_ref_rad))
        if self._transfer_pending:
            self._transfer_pending = False
            last = self._last_command
            self.transfer[0], self.transfer[1] = last.roll_rad - roll_law, last.pitch_rad - pitch_law
        roll_wanted, pitch_wanted = roll_law + self.transfer[0], pitch_law + self.transfer[1]
        tilt = self.loop.max_tilt_rad
        roll, pitch = _clip(roll_wanted, -tilt, tilt), _clip(pitch_wanted, -tilt, tilt)
        g = self.loop.gravity_m_s2
        c, s = math.cos(est.yaw_rad), math.sin(est.yaw_rad)
        self.commanded = (g * (pitch_wanted * c + roll_wanted * s),
                          g * (pitch_wanted * s - roll_wanted * c), self.commanded[2])
        if roll == roll_wanted and pitch == pitch_wanted:
            return roll, pitch, yaw, self.commanded[0], self.commanded[1]
        return roll, pitch, yaw, g * (pitch * c + roll * s), g * (pitch * s - roll * c)

    def _yaw_rate(self, yaw_rad: float, yaw_ref_rad: float, ref) -> float:
        """The reference's yaw rate (w_d of the attitude stage), within +-yaw_rate.max_rad_s:
        Lee's attitude error already turns the heading; a heading-error term here would
        count it twice."""
        limit = self.loop.max_yaw_rate_rad_s
        return _clip(ref.angular_velocity_rad_s[2], -limit, limit)

    def _reset_state(self, applied) -> None:
        """The law has no memory; a transfer in progress ends (ground idle, swaps)."""
        self.transfer = [0.0, 0.0, 0.0]
        self._transfer_pending = False

    def internals(self) -> dict[str, float]:
        m = self.mass_kg
        out = {}
        for k, a in enumerate(AXES):
            out[f'kp_{a}'] = self.position_gain[k] / m
            out[f'kd_{a}'] = self.velocity_gain[k] / m
            out[f'f_des_{a}'] = self.force[k]
        out['transfer_roll'], out['transfer_pitch'], out['transfer_thrust'] = self.transfer
        out.update(self.common_internals())
        return out


class LeeAttitudeController:
    """The attitude stage of RotorS's Lee controller; see the module docstring. The
    attitude-controller interface (docs/plugins.md). It has no integrator (``integral`` is
    empty) and no other memory but the last rotor speeds it sent."""

    name = 'lee'
    #: The command's fields this law uses (the attitude loop checks them, finite).
    command_fields = ('roll_rad', 'pitch_rad', 'yaw_rad', 'thrust_n', 'yaw_rate_rad_s')
    SPECS = LEE_ATTITUDE_SPECS
    internal_names = (tuple(f'torque_{a}' for a in AXES) + tuple(f'error_rotation_{a}' for a in AXES)
                      + tuple(f'error_rate_{a}_rad_s' for a in AXES))

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        values = read_params(LEE_ATTITUDE_SPECS, params, where, allow_unknown=True)
        vehicle = VehicleParams.from_params(params, where)
        self.inertia_kg_m2 = tuple(vehicle.inertia_kg_m2)
        # RotorS's normalisation: angular acceleration per unit error (1/s^2, 1/s).
        self.attitude_gain_1_s2 = tuple(k / j for k, j in zip(values['lee.attitude_gain'],
                                                              self.inertia_kg_m2))
        self.angular_rate_gain_1_s = tuple(k / j for k, j in zip(values['lee.angular_rate_gain'],
                                                                 self.inertia_kg_m2))
        self.mixer = Mixer(vehicle, values['mixer.max_collective_boost_fraction']
                           * vehicle.max_total_thrust_n())
        self.integral: list[float] = []
        self.error_rotation = (0.0, 0.0, 0.0)
        self.error_rate_rad_s = (0.0, 0.0, 0.0)
        self.torque_n_m = (0.0, 0.0, 0.0)
        self._stopped = tuple(0.0 for _ in self.mixer.rotor_speeds_rad_s(0.0, (0.0, 0.0, 0.0)))
        self._last_speeds = self._stopped

    def reset(self) -> None:
        """Nothing to reset: the law has no memory."""

    def torque(self, odom: OdometrySample, command: AttitudeThrustCommand) -> tuple[float, float, float]:
        """tau = J a for this attitude and command (N m, body); sets the errors."""
        q, w = odom.orientation_wxyz, odom.angular_velocity_body_rad_s
        r = rotation_matrix(q[0], q[1], q[2], q[3]).tolist()
        rd = matrix_from_euler_zyx(command.roll_rad, command.pitch_rad, command.yaw_rad)
        # m = R_d^T R; its transpose is R^T R_d.
        m = [[rd[0][i] * r[0][j] + rd[1][i] * r[1][j] + rd[2][i] * r[2][j] for j in range(3)]
             for i in range(3)]
        e_r = (0.5 * (m[2][1] - m[1][2]), 0.5 * (m[0][2] - m[2][0]), 0.5 * (m[1][0] - m[0][1]))
        # R^T R_d (0, 0, r_d): its third column, m's third row, times r_d.
        rate = command.yaw_rate_rad_s
        e_w = (w[0] - m[2][0] * rate, w[1] - m[2][1] * rate, w[2] - m[2][2] * rate)
        kr, kw, j = self.attitude_gain_1_s2, self.angular_rate_gain_1_s, self.inertia_kg_m2
        self.error_rotation, self.error_rate_rad_s = e_r, e_w
        return tuple(j[k] * (-kr[k] * e_r[k] - kw[k] * e_w[k]) for k in range(3))

    def update(self, odom: OdometrySample, command: AttitudeThrustCommand) -> MotorSpeedCommand:
        """Rotor speeds for ``command`` given the attitude in ``odom`` (checked by the
        attitude loop). Without memory, a repeated odometry stamp needs no refusal."""
        self.torque_n_m = self.torque(odom, command)
        if command.thrust_n <= 0.0:
            # No thrust asked (on the ground): rotors stopped.
            self._last_speeds = self._stopped
            return MotorSpeedCommand(odom.stamp_ns, self._last_speeds)
        self._last_speeds = self.mixer.rotor_speeds_rad_s(command.thrust_n, self.torque_n_m)
        return MotorSpeedCommand(odom.stamp_ns, self._last_speeds)

    def rotor_speeds_rad_s(self, thrust_n: float):
        """Equal rotor speeds for a pure collective thrust (the failsafe's open-loop descent)."""
        return self.mixer.rotor_speeds_rad_s(thrust_n, (0.0, 0.0, 0.0))

    def hold_command(self, stamp_ns: int) -> MotorSpeedCommand:
        """What to send when an input is refused: the last rotor speeds."""
        return MotorSpeedCommand(stamp_ns, self._last_speeds)

    def internals(self) -> dict[str, float]:
        values = (*self.torque_n_m, *self.error_rotation, *self.error_rate_rad_s)
        return dict(zip(self.internal_names, (float(v) for v in values)))


__all__ = ['LEE_ATTITUDE_SPECS', 'LEE_POSITION_SPECS', 'LeeAttitudeController',
           'LeePositionController', 'desired_rotation']
