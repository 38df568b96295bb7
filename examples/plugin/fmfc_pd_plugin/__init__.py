"""Example fmfc_ros controllers (docs/plugins.md).

PdPositionController: a cascaded PD with gravity feed-forward on the nominal mass,
    a = x''_d - kp e - kd e',   u_x = a_x,  u_y = a_y,  u1 = m (g + a_z),
where the base class (fmfc_ros.control.position.PositionController) turns (u_x, u_y, u1)
into roll, pitch and thrust, limits them and idles on the ground.

PdAttitudeController: torque = J (kp e - kd w) per axis, through fmfc_ros's "+" mixer.
"""
from fmfc_ros.control.mixer import Mixer
from fmfc_ros.control.position import PositionController, check_finite
from fmfc_ros.model.rotation import euler_zyx, wrap_angle
from fmfc_ros.model.samples import MotorSpeedCommand
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams


def _gains(name, description, unit, default):
    return Spec(name, 'float[]', description + ' (x, y, z)', unit, low=0.0, high=100.0,
                length=3, default=default)


class PdPositionController(PositionController):
    name = 'pd'
    SPECS = (_gains('pd.kp', 'position gain', '1/s^2', (2.0, 2.0, 6.0)),
             _gains('pd.kd', 'velocity gain', '1/s', (2.5, 2.5, 4.0)),
             Spec('pd.ground_idle', 'bool', 'no thrust while the reference asks to stay on the '
                  'ground', default=True))
    internal_names = ('a_x', 'a_y', 'a_z', 'u_x', 'u_y', 'u1', 'u_x_applied', 'u_y_applied',
                      'u1_applied', 'idle')

    def __init__(self, loop, params, where):
        values = read_params(self.SPECS, params, where, allow_unknown=True)
        super().__init__(loop, values['pd.ground_idle'])
        self.kp, self.kd = values['pd.kp'], values['pd.kd']
        self.accel = (0.0, 0.0, 0.0)

    def _virtual_inputs(self, est, errors, dt_s):
        a = tuple(errors.reference_acceleration_m_s2[k] - self.kp[k] * errors.error_m[k]
                  - self.kd[k] * errors.error_rate_m_s[k] for k in range(3))
        self.accel = a
        return a[0], a[1], self.loop.nominal_mass_kg * (self.loop.gravity_m_s2 + a[2])

    def _reset_state(self, applied):
        pass   # no memory: nothing to reset for a bumpless start

    def internals(self):
        return {'a_x': self.accel[0], 'a_y': self.accel[1], 'a_z': self.accel[2],
                **self.common_internals()}


class PdAttitudeController:
    name = 'pd_attitude'
    SPECS = (Spec('pd_attitude.kp', 'float[]', 'angle gain (roll, pitch, yaw)', '1/s^2',
                  low=0.0, high=1e4, length=3, default=(400.0, 400.0, 36.0)),
             Spec('pd_attitude.kd', 'float[]', 'body-rate gain (roll, pitch, yaw)', '1/s',
                  low=0.0, high=1e3, length=3, default=(32.0, 32.0, 9.6)))
    internal_names = ('torque_x', 'torque_y', 'torque_z')

    def __init__(self, params, where):
        values = read_params(self.SPECS, params, where, allow_unknown=True)
        self.kp, self.kd = values['pd_attitude.kp'], values['pd_attitude.kd']
        vehicle = VehicleParams.from_params(params, where)
        self.inertia = vehicle.inertia_kg_m2
        self.mixer = Mixer(vehicle)
        self.integral = []
        self.torque = (0.0, 0.0, 0.0)
        self._last = (0.0, 0.0, 0.0, 0.0)

    def update(self, odom, command):
        check_finite(odom.orientation_wxyz, 'odometry orientation')
        check_finite(odom.angular_velocity_body_rad_s, 'odometry angular velocity')
        roll, pitch, yaw = euler_zyx(*odom.orientation_wxyz)
        error = (command.roll_rad - roll, command.pitch_rad - pitch,
                 wrap_angle(command.yaw_rad - yaw))
        rates = odom.angular_velocity_body_rad_s
        self.torque = tuple(self.inertia[k] * (self.kp[k] * error[k] - self.kd[k] * rates[k])
                            for k in range(3))
        speeds = (self.mixer.rotor_speeds_rad_s(command.thrust_n, self.torque)
                  if command.thrust_n > 0.0 else (0.0,) * 4)
        self._last = speeds
        return MotorSpeedCommand(odom.stamp_ns, speeds)

    def hold_command(self, stamp_ns):
        return MotorSpeedCommand(stamp_ns, self._last)

    def rotor_speeds_rad_s(self, thrust_n):
        return self.mixer.rotor_speeds_rad_s(thrust_n, (0.0, 0.0, 0.0))

    def internals(self):
        return dict(zip(self.internal_names, self.torque))
