"""The vehicle and world description (``config/hummingbird.yaml``, ``config/world.yaml``).

One loader for the facts both sides share: the plant uses them as the true vehicle
(after scenario overrides), the controllers and the mixer as their nominal model.
Rotor ``i`` (0..3) is the paper's rotor ``i + 1``: front, left, back, right in the
"+" layout, body frame FLU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from fmfc_ros.params.files import ParameterError, config_path, params_for_node
from fmfc_ros.params.spec import Spec, read_params

VEHICLE_SPECS = (
    Spec('mass_kg', 'float', 'total mass of the vehicle', 'kg', low=0.0, low_open=True, high=100.0),
    Spec('inertia_kg_m2', 'float[]', 'diagonal inertia Jx, Jy, Jz about the centre of gravity',
         'kg m^2', low=0.0, low_open=True, high=100.0, length=3),
    Spec('arm_length_m', 'float', 'distance from the centre of gravity to each rotor axis', 'm',
         low=0.0, low_open=True, high=10.0),
    Spec('rotor_height_m', 'float', 'height of the rotor plane above the centre of gravity', 'm',
         low=-1.0, high=1.0),
    Spec('thrust_coefficient_n_s2', 'float', 'C_f: rotor thrust T = C_f omega^2', 'N s^2',
         low=0.0, low_open=True, high=1.0),
    Spec('moment_constant_m', 'float', 'C_m: rotor drag torque = C_m T', 'm',
         low=0.0, low_open=True, high=1.0),
    Spec('rotor_directions', 'int[]', 'spin direction per rotor, +1 counter-clockwise seen '
         'from above, -1 clockwise', '', low=-1, high=1, length=4),
    Spec('rotor_inertia_kg_m2', 'float', 'spin-axis inertia of one rotor', 'kg m^2',
         low=0.0, high=1.0),
    Spec('motor_time_constant_up_s', 'float', 'first-order motor lag when spinning up', 's',
         low=0.0, low_open=True, high=10.0),
    Spec('motor_time_constant_down_s', 'float', 'first-order motor lag when spinning down', 's',
         low=0.0, low_open=True, high=10.0),
    Spec('max_rotor_speed_rad_s', 'float', 'upper rotor speed limit', 'rad/s',
         low=0.0, low_open=True, high=1.0e5),
    Spec('rotor_drag_coefficient_n_s2_m', 'float', 'rotor drag F = -|omega| c v_perp', 'N s^2/m',
         low=0.0, high=1.0),
    Spec('rolling_moment_coefficient_n_s2', 'float', 'rolling moment M = -|omega| c v_perp',
         'N s^2', low=0.0, high=1.0),
    Spec('body_drag_coefficient_n_s_m', 'float[]', 'linear airframe drag per body axis, '
         'F_b = -c v_air_b', 'N s/m', low=0.0, high=100.0, length=3),
    Spec('landing_gear_height_m', 'float', 'height of the centre of gravity above flat ground '
         'when resting on it', 'm', low=0.0, high=10.0),
)

WORLD_SPECS = (
    Spec('gravity_m_s2', 'float', 'gravitational acceleration along -z (ENU)', 'm/s^2',
         low=0.0, high=100.0),
    Spec('ground_height_m', 'float', 'height of the flat ground in the world frame', 'm',
         low=-1.0e4, high=1.0e4),
)


@dataclass(frozen=True)
class VehicleParams:
    """Physical constants of a "+" quadrotor, SI units (see VEHICLE_SPECS)."""

    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    arm_length_m: float
    rotor_height_m: float
    thrust_coefficient_n_s2: float
    moment_constant_m: float
    rotor_directions: tuple[int, int, int, int]
    rotor_inertia_kg_m2: float
    motor_time_constant_up_s: float
    motor_time_constant_down_s: float
    max_rotor_speed_rad_s: float
    rotor_drag_coefficient_n_s2_m: float
    rolling_moment_coefficient_n_s2: float
    body_drag_coefficient_n_s_m: tuple[float, float, float]
    landing_gear_height_m: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str,
                    prefix: str = 'vehicle.') -> 'VehicleParams':
        values = read_params(VEHICLE_SPECS, params, where, prefix)
        if any(d not in (-1, 1) for d in values['rotor_directions']):
            raise ParameterError(f'{where}: parameter {prefix}rotor_directions = '
                                 f'{list(values["rotor_directions"])} must hold only -1 and +1')
        if sum(values['rotor_directions']) != 0:
            raise ParameterError(f'{where}: parameter {prefix}rotor_directions = '
                                 f'{list(values["rotor_directions"])} must turn two rotors each way')
        return cls(**values)

    def scaled(self, **changes: Any) -> 'VehicleParams':
        """A copy with some fields replaced (scenario overrides)."""
        return replace(self, **changes)

    # -- derived quantities -------------------------------------------------------
    def rotor_positions_m(self) -> np.ndarray:
        """(4, 3) rotor hub positions in the body frame: front, left, back, right."""
        arm, h = self.arm_length_m, self.rotor_height_m
        return np.array([[arm, 0.0, h], [0.0, arm, h], [-arm, 0.0, h], [0.0, -arm, h]])

    def hover_rotor_speed_rad_s(self, gravity_m_s2: float) -> float:
        """Rotor speed at which four equal rotors carry the weight: sqrt(m g / (4 C_f))."""
        return math.sqrt(self.mass_kg * gravity_m_s2 / (4.0 * self.thrust_coefficient_n_s2))

    def max_total_thrust_n(self) -> float:
        return 4.0 * self.thrust_coefficient_n_s2 * self.max_rotor_speed_rad_s ** 2


@dataclass(frozen=True)
class World:
    gravity_m_s2: float
    ground_height_m: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str, prefix: str = 'world.') -> 'World':
        return cls(**read_params(WORLD_SPECS, params, where, prefix))


def load_vehicle(files: Sequence[str | Path] | None = None, node_fqn: str = '/vehicle') -> VehicleParams:
    """Vehicle parameters from parameter files (default: the packaged hummingbird.yaml)."""
    files = list(files) if files else [config_path('hummingbird.yaml')]
    where = ', '.join(str(f) for f in files)
    return VehicleParams.from_params(params_for_node(files, node_fqn), where)


def load_world(files: Sequence[str | Path] | None = None, node_fqn: str = '/world') -> World:
    files = list(files) if files else [config_path('world.yaml')]
    where = ', '.join(str(f) for f in files)
    return World.from_params(params_for_node(files, node_fqn), where)
