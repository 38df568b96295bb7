"""Open-loop checks of the plant against closed-form physics, printed by ``fmfc plant``."""
from __future__ import annotations

import math
from dataclasses import dataclass

from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.plant import Quadrotor

MS = 1_000_000


@dataclass(frozen=True)
class Check:
    name: str
    simulated: float
    expected: float
    unit: str

    @property
    def error(self) -> float:
        return self.simulated - self.expected


def plant_checks(vehicle: VehicleParams, world: World) -> list[Check]:
    hover = vehicle.hover_rotor_speed_rad_s(world.gravity_m_s2)
    n = vehicle.rotor_count
    checks = []

    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, 2.0),
                      initial_rotor_speed_rad_s=[hover] * n)
    plant.advance([hover] * n, 10_000 * MS)
    checks.append(Check('hover 10 s at sqrt(mg/sum Cf): altitude', plant.state().position_m[2], 2.0, 'm'))

    still = vehicle.scaled(body_drag_coefficient_n_s_m=(0.0, 0.0, 0.0))
    step = 1.1 * hover
    plant = Quadrotor(still, world, initial_position_m=(0, 0, 2.0),
                      initial_rotor_speed_rad_s=[step] * n)
    plant.advance([step] * n, 1000 * MS)
    accel = vehicle.total_thrust_coefficient_n_s2() * step ** 2 / vehicle.mass_kg - world.gravity_m_s2
    checks.append(Check('+10% rotor speed for 1 s: climb', plant.state().position_m[2] - 2.0,
                        0.5 * accel, 'm'))

    for label, tau, start, target in (
            ('up', vehicle.motor_time_constant_up_s, 0.0, hover),
            ('down', vehicle.motor_time_constant_down_s, hover, 0.0)):
        plant = Quadrotor(vehicle, world, physics_rate_hz=4000, initial_position_m=(0, 0, 5.0),
                          initial_rotor_speed_rad_s=[start] * n, ground_contact=False)
        plant.advance([target] * n, int(round(tau * 1e9)))
        reached = (plant.state().rotor_speed_rad_s[0] - start) / (target - start)
        checks.append(Check(f'motor step {label}: fraction reached at tau', reached,
                            1 - math.exp(-1), ''))

    plant = Quadrotor(vehicle, world, initial_position_m=(0, 0, world.ground_height_m + vehicle.landing_gear_height_m))
    plant.advance([0.9 * hover] * n, 5000 * MS)
    checks.append(Check('on ground 5 s at 90% hover speed: altitude',
                        plant.state().position_m[2], world.ground_height_m
                        + vehicle.landing_gear_height_m, 'm'))
    return checks
