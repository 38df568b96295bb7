"""The simulated multirotor: state, motors, wind and ground, advanced in fixed steps.

``Quadrotor.advance(command, duration_ns)`` holds a rotor-speed command (zero-order hold,
as a motor controller does between messages) and integrates the dynamics with RK4 at the
physics rate (default 1 kHz). Time is kept in integer nanoseconds so that runs are exact
and deterministic. This class has no ROS in it. ``sim_node.config.SimConfig.build_plant``
builds it for ``fmfc_ros.loops.plant.PlantLoop``, which drives it both in the simulator
node (``fmfc_ros.nodes.sim``) and in the in-process engine (``fmfc_ros.engine.flight``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from numba import njit

from fmfc_ros.model.rotation import rotation_entries
from fmfc_ros.model.samples import NS_PER_S, OdometrySample
from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.dynamics import STATE_SIZE, advance_plain, plant_constants
from sim_node.motors import motor_lag
from sim_node.wind import Wind


@njit(cache=True)
def body_velocity(qw, qx, qy, qz, vx, vy, vz):
    """R(q)^T v: a world velocity in the body frame."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(qw, qx, qy, qz)
    return (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz,
            r02 * vx + r12 * vy + r22 * vz)


@dataclass(frozen=True)
class PlantState:
    """True state at ``stamp_ns``: position/velocity in the world, rate in the body frame."""

    stamp_ns: int
    position_m: np.ndarray
    velocity_world_m_s: np.ndarray
    orientation_wxyz: np.ndarray
    body_rate_rad_s: np.ndarray
    rotor_speed_rad_s: np.ndarray
    landed: bool

    def velocity_body_m_s(self) -> np.ndarray:
        q, v = self.orientation_wxyz, self.velocity_world_m_s
        return np.array(body_velocity(float(q[0]), float(q[1]), float(q[2]), float(q[3]),
                                      float(v[0]), float(v[1]), float(v[2])))

    def ground_truth(self) -> OdometrySample:
        """The odometry a perfect sensor reports (twist in the body frame)."""
        return OdometrySample(
            stamp_ns=self.stamp_ns,
            position_m=tuple(float(v) for v in self.position_m),
            orientation_wxyz=tuple(float(v) for v in self.orientation_wxyz),
            linear_velocity_body_m_s=tuple(float(v) for v in self.velocity_body_m_s()),
            angular_velocity_body_rad_s=tuple(float(v) for v in self.body_rate_rad_s),
        )


class Quadrotor:
    """Rigid-body multirotor with RotorS motors and aerodynamics; the rotor speed command
    has one entry per rotor of ``vehicle`` (``vehicle.rotor_count``)."""

    def __init__(self, vehicle: VehicleParams, world: World, wind: Wind | None = None,
                 physics_rate_hz: float = 1000.0,
                 initial_position_m=(0.0, 0.0, 0.06),
                 initial_orientation_wxyz=(1.0, 0.0, 0.0, 0.0),
                 initial_velocity_world_m_s=(0.0, 0.0, 0.0),
                 initial_body_rate_rad_s=(0.0, 0.0, 0.0),
                 initial_rotor_speed_rad_s=None,
                 ground_contact: bool = True) -> None:
        period_ns = NS_PER_S / physics_rate_hz
        if physics_rate_hz <= 0 or period_ns != int(period_ns):
            raise ValueError(f'physics_rate_hz = {physics_rate_hz} must give a whole number of '
                             'nanoseconds per step (e.g. 500, 1000, 2000, 4000)')
        self.vehicle = vehicle
        self.world = world
        self.wind = wind if wind is not None else Wind()
        self.physics_period_ns = int(period_ns)
        self._dt_s = self.physics_period_ns / NS_PER_S
        self._constants = plant_constants(vehicle, world, ground_contact)
        self._lag = motor_lag(vehicle, self._dt_s)
        self._constants_plain, self._lag_plain = tuple(self._constants), tuple(self._lag)
        self._still_air = type(self.wind) is Wind
        self._zeros: dict[int, np.ndarray] = {}
        self._max_speed = vehicle.max_rotor_speed_rad_s
        q = np.asarray(initial_orientation_wxyz, dtype=np.float64)
        if not np.isclose(np.linalg.norm(q), 1.0, atol=1e-9):
            raise ValueError(f'initial_orientation_wxyz {list(q)} is not a unit quaternion')
        self._x = np.zeros(STATE_SIZE)
        self._x[0:3] = initial_position_m
        self._x[3:6] = initial_velocity_world_m_s
        self._x[6:10] = q
        self._x[10:13] = initial_body_rate_rad_s
        self.rotor_count = vehicle.rotor_count
        if initial_rotor_speed_rad_s is None:
            initial_rotor_speed_rad_s = (0.0,) * self.rotor_count
        self._rotor_speed = np.clip(np.asarray(initial_rotor_speed_rad_s, dtype=np.float64),
                                    0.0, self._max_speed)
        if self._rotor_speed.shape != (self.rotor_count,):
            raise ValueError(f'initial_rotor_speed_rad_s has {self._rotor_speed.size} entries; '
                             f'the vehicle has {self.rotor_count} rotors')
        contact = self._constants.contact_height_m
        # At rest at or below the contact height (ground + landing gear): resting on the
        # ground, whatever the airframe's landing gear (one start position for all).
        if ground_contact and self._x[2] < contact - 1e-9 and np.any(self._x[3:6]):
            raise ValueError(f'initial altitude {self._x[2]} m is below the contact height '
                             f'{contact} m (ground + landing gear) with a velocity')
        self._landed = bool(ground_contact and self._x[2] <= contact + 1e-9
                            and not np.any(self._x[3:6]))
        if self._landed:
            self._x[2] = contact
        self.stamp_ns = 0
        # RK4 stage instants within a step: t, t + dt/2, t + dt.
        self._stage_offsets_ns = np.array([0.0, 0.5, 1.0]) * self.physics_period_ns

    @property
    def landed(self) -> bool:
        return self._landed

    def advance(self, rotor_speed_command_rad_s, duration_ns: int) -> None:
        """Hold the command for ``duration_ns`` (a whole number of physics steps)."""
        n_steps, rest = divmod(int(duration_ns), self.physics_period_ns)
        if rest or n_steps <= 0:
            raise ValueError(f'duration {duration_ns} ns is not a positive multiple of the physics '
                             f'period {self.physics_period_ns} ns')
        command = self._clipped_command(rotor_speed_command_rad_s)
        if self._still_air:
            # Still air is zero everywhere: the same arrays serve every call.
            air = force = self._zeros.get(n_steps)
            if air is None:
                air = force = self._zeros[n_steps] = np.zeros((n_steps, 3, 3))
        else:
            starts = self.stamp_ns + self.physics_period_ns * np.arange(n_steps)
            times_s = (starts[:, None] + self._stage_offsets_ns[None, :]) / NS_PER_S
            air, force = self.wind.sample(times_s)
            air, force = np.ascontiguousarray(air), np.ascontiguousarray(force)
        self._landed = advance_plain(self._x, self._rotor_speed, self._landed, command, air, force,
                                     self._dt_s, self._lag_plain, self._constants_plain)
        self.stamp_ns += n_steps * self.physics_period_ns

    def _clipped_command(self, speeds) -> np.ndarray:
        """The command clipped to 0 .. max speed as np.clip does (NaN stays NaN, -0.0
        stays -0.0); ValueError unless one value per rotor, none NaN. A tuple of numbers
        (what the loops hold) skips numpy's conversion of a sequence."""
        top = self._max_speed
        n = self.rotor_count
        if type(speeds) is tuple and len(speeds) == n:
            clipped = [0.0 if v < 0.0 else top if v > top else v for v in speeds]
            if sum(clipped) <= n * top:  # False for NaN
                return np.array(clipped, dtype=np.float64)
        command = np.clip(np.asarray(speeds, dtype=np.float64), 0.0, top)
        if command.shape != (n,) or not np.all(np.isfinite(command)):
            raise ValueError(f'rotor speed command must be {n} finite values (one per rotor), '
                             f'got {command!r}')
        return command

    def air_velocity_m_s(self, stamp_ns: int | None = None) -> np.ndarray:
        """Air velocity (world) at ``stamp_ns`` (default: the current time)."""
        stamp_ns = self.stamp_ns if stamp_ns is None else stamp_ns
        air, _ = self.wind.sample(np.array([stamp_ns / NS_PER_S]))
        return air[0]

    def ground_truth(self) -> OdometrySample:
        """``state().ground_truth()`` without the state's copies (once per instant in a run)."""
        values = self._x.tolist()
        # The same kernel as PlantState.velocity_body_m_s and the compiled loop.
        v = body_velocity(values[6], values[7], values[8], values[9], values[3], values[4],
                          values[5])
        return OdometrySample(self.stamp_ns, (values[0], values[1], values[2]),
                              (values[6], values[7], values[8], values[9]), v,
                              (values[10], values[11], values[12]))

    def state(self) -> PlantState:
        return PlantState(self.stamp_ns, self._x[0:3].copy(), self._x[3:6].copy(),
                          self._x[6:10].copy(), self._x[10:13].copy(),
                          self._rotor_speed.copy(), self._landed)
