"""The vehicle and world description (``config/vehicles/<name>.yaml``, ``config/world.yaml``).

One loader for the facts both sides share: the plant uses them as the true vehicle
(after scenario overrides), the controllers and the mixer as their nominal model. A
vehicle has any number of rotors, described as RotorS describes them (its
``rotor_configuration``): per rotor its angle about the body z axis from the body x axis
(FLU), its arm length, thrust and moment constants and spin direction. From that one
geometry come the rotor hub positions and the allocation matrix that the plant's wrench,
the mixers and the 3D scene all use.

``vehicle_name`` picks the file: a name of ``config/vehicles/`` or a path to a YAML file
of the same form (``vehicle_file``). The nodes declare ``vehicle.*`` with that file's
values as defaults (``fmfc_ros.graph.node_types``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from fmfc_ros.params.files import ParameterError, config_dir, config_path, params_for_node
from fmfc_ros.params.spec import Spec, read_params

#: Where the packaged vehicle files live, under the config directory.
VEHICLES_DIR = 'vehicles'
#: The most rotors a vehicle file may describe (the plant's work grows with the count).
MAX_ROTORS = 16

VEHICLE_NAME_SPEC = Spec(
    'vehicle_name', 'str', 'the airframe: a vehicle file of config/vehicles/ by name '
    '(hummingbird, pelican, firefly) or a path to a vehicle file (*.yaml); it gives the '
    'defaults of every vehicle.* parameter')


def _rotors(name: str, description: str, unit: str, kind: str = 'float[]', **range_: Any) -> Spec:
    return Spec(f'rotors.{name}', kind, f'per rotor: {description}', unit, **range_)


VEHICLE_SPECS = (
    Spec('mass_kg', 'float', 'total mass of the vehicle', 'kg', low=0.0, low_open=True, high=100.0),
    Spec('inertia_kg_m2', 'float[]', 'diagonal inertia Jx, Jy, Jz about the centre of gravity',
         'kg m^2', low=0.0, low_open=True, high=100.0, length=3),
    Spec('rotor_height_m', 'float', 'height of the rotor plane above the centre of gravity', 'm',
         low=-1.0, high=1.0),
    _rotors('angle_rad', 'angle of the arm about body z from body x (FLU), RotorS\'s angle',
            'rad', low=-2.0 * math.pi, high=2.0 * math.pi),
    _rotors('arm_length_m', 'distance from the centre of gravity to the rotor axis', 'm',
            low=0.0, low_open=True, high=10.0),
    _rotors('thrust_coefficient_n_s2', 'C_f: rotor thrust T = C_f omega^2 (RotorS '
            'rotor_force_constant)', 'N s^2', low=0.0, low_open=True, high=1.0),
    _rotors('moment_constant_m', 'C_m: rotor drag torque = C_m T (RotorS rotor_moment_constant)',
            'm', low=0.0, low_open=True, high=1.0),
    _rotors('direction', 'spin direction, +1 counter-clockwise seen from above, -1 clockwise',
            '', kind='int[]', low=-1, high=1),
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

#: The per-rotor parameters (``vehicle.rotors.<field>``, all of one length: the rotor
#: count) and the VehicleParams attribute each becomes.
ROTOR_ATTRIBUTES = {'angle_rad': 'rotor_angles_rad', 'arm_length_m': 'rotor_arm_lengths_m',
                    'thrust_coefficient_n_s2': 'rotor_thrust_coefficients_n_s2',
                    'moment_constant_m': 'rotor_moment_constants_m',
                    'direction': 'rotor_directions'}

WORLD_SPECS = (
    Spec('gravity_m_s2', 'float', 'gravitational acceleration along -z (ENU)', 'm/s^2',
         low=0.0, high=100.0),
    Spec('ground_height_m', 'float', 'height of the flat ground in the world frame', 'm',
         low=-1.0e4, high=1.0e4),
)

#: Smallest singular value of the allocation (relative to its largest) for a vehicle whose
#: rotors can produce every thrust and torque: below it the layout is refused as singular.
_SINGULAR_RATIO = 1.0e-9


def _quarter_turn_cos_sin(angle_rad: float) -> tuple[float, float]:
    """cos and sin of an arm angle, exact for arms on the body axes: RotorS writes those
    angles as decimals of pi/2 (1.57079632679), and a rotor meant to lie on an axis then
    lies on it (no 1e-11 m lever arm) and the "+" layout keeps exact zeros."""
    quarter = angle_rad / (0.5 * math.pi)
    k = round(quarter)
    if abs(quarter - k) < 1e-9:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(angle_rad), math.sin(angle_rad)


@dataclass(frozen=True)
class VehicleParams:
    """Physical constants of a multirotor, SI units (see VEHICLE_SPECS); the ``rotor_*``
    tuples hold one entry per rotor, in the order of the rotor speed command."""

    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    rotor_height_m: float
    rotor_angles_rad: tuple[float, ...]
    rotor_arm_lengths_m: tuple[float, ...]
    rotor_thrust_coefficients_n_s2: tuple[float, ...]
    rotor_moment_constants_m: tuple[float, ...]
    rotor_directions: tuple[int, ...]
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
        v = read_params(VEHICLE_SPECS, params, where, prefix, allow_unknown=False)
        vehicle = cls(**{ROTOR_ATTRIBUTES[name[len('rotors.'):]] if name.startswith('rotors.')
                         else name: value for name, value in v.items()})
        vehicle.check(where, prefix)
        return vehicle

    def check(self, where: str, prefix: str = 'vehicle.') -> None:
        """Refuse a rotor configuration no controller can fly, naming the parameter."""
        name = f'{prefix}rotors'
        counts = {f: len(getattr(self, a)) for f, a in ROTOR_ATTRIBUTES.items()}
        n = counts['angle_rad']
        if n == 0:
            raise ParameterError(f'{where}: parameter {name}.angle_rad is empty: a vehicle '
                                 f'needs 4 to {MAX_ROTORS} rotors')
        if any(c != n for c in counts.values()):
            raise ParameterError(f'{where}: the {name}.* lists differ in length ('
                                 + ', '.join(f'{f}: {c}' for f, c in counts.items())
                                 + '): each needs one entry per rotor')
        if not 4 <= n <= MAX_ROTORS:
            raise ParameterError(f'{where}: {n} rotors in {name}.*: accepted 4 to {MAX_ROTORS} '
                                 '(fewer cannot give a thrust and three torques)')
        directions = list(self.rotor_directions)
        if any(d not in (-1, 1) for d in directions):
            raise ParameterError(f'{where}: parameter {name}.direction = {directions} must hold '
                                 'only -1 and +1')
        if sum(directions) != 0:
            raise ParameterError(f'{where}: parameter {name}.direction = {directions} must turn '
                                 'as many rotors each way (the drag torques cancel in hover)')
        singular = np.linalg.svd(self.allocation_matrix(), compute_uv=False)
        if singular[-1] < _SINGULAR_RATIO * singular[0]:
            raise ParameterError(f'{where}: the rotor configuration {name}.* is singular: its '
                                 'allocation matrix (thrust and three torques from the rotor '
                                 f'thrusts) has rank {int(np.sum(singular >= _SINGULAR_RATIO * singular[0]))} '
                                 '< 4, so some torque cannot be produced')

    def scaled(self, **changes: Any) -> 'VehicleParams':
        """A copy with some fields replaced (scenario overrides)."""
        return replace(self, **changes)

    # -- derived quantities -------------------------------------------------------
    @property
    def rotor_count(self) -> int:
        return len(self.rotor_angles_rad)

    def rotor_positions_m(self) -> np.ndarray:
        """(N, 3) rotor hub positions in the body frame (FLU)."""
        out = np.empty((self.rotor_count, 3))
        for i, (angle, arm) in enumerate(zip(self.rotor_angles_rad, self.rotor_arm_lengths_m)):
            c, s = _quarter_turn_cos_sin(angle)
            out[i] = (arm * c, arm * s, self.rotor_height_m)
        return out

    def allocation_matrix(self) -> np.ndarray:
        """(4, N): (u1, u2, u3, u4) = A T for rotor thrusts T (N): the total thrust and the
        body torques about x, y, z from thrust lever arms and drag torques (RotorS's
        allocation, in thrusts instead of squared speeds)."""
        positions = self.rotor_positions_m()
        return np.vstack([
            np.ones(self.rotor_count),
            positions[:, 1],
            -positions[:, 0],
            -np.asarray(self.rotor_directions, dtype=np.float64)
            * np.asarray(self.rotor_moment_constants_m, dtype=np.float64),
        ])

    def total_thrust_coefficient_n_s2(self) -> float:
        """Sum of the rotors' C_f: thrust of all rotors at one speed is this times omega^2."""
        return math.fsum(self.rotor_thrust_coefficients_n_s2)

    def hover_rotor_speed_rad_s(self, gravity_m_s2: float) -> float:
        """Rotor speed at which all rotors, equal, carry the weight: sqrt(m g / sum C_f)."""
        return math.sqrt(self.mass_kg * gravity_m_s2 / self.total_thrust_coefficient_n_s2())

    def max_total_thrust_n(self) -> float:
        return self.total_thrust_coefficient_n_s2() * self.max_rotor_speed_rad_s ** 2

    def uniform(self, attribute: str) -> float:
        """The one value every rotor shares of ``attribute`` (e.g. ``rotor_arm_lengths_m``),
        for a law written for identical rotors; ValueError naming it otherwise."""
        values = set(getattr(self, attribute))
        if len(values) != 1:
            raise ValueError(f'the rotors differ in {attribute} ({sorted(values)}); this law '
                             'assumes identical rotors')
        return values.pop()


@dataclass(frozen=True)
class World:
    gravity_m_s2: float
    ground_height_m: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str, prefix: str = 'world.') -> 'World':
        return cls(**read_params(WORLD_SPECS, params, where, prefix))


def vehicle_names() -> tuple[str, ...]:
    """The packaged airframes (config/vehicles/*.yaml)."""
    return tuple(sorted(p.stem for p in (config_dir() / VEHICLES_DIR).glob('*.yaml')))


def vehicle_file(vehicle_name: Any, where: str = 'vehicle_name') -> Path:
    """The vehicle file ``vehicle_name`` names: a packaged airframe or a path (``*.yaml``)."""
    name = VEHICLE_NAME_SPEC.check(vehicle_name, where)
    if name.endswith(('.yaml', '.yml')) or '/' in name:
        path = Path(name).expanduser()
        if not path.is_file():
            raise ParameterError(f'{where}: parameter \'vehicle_name\' = {name!r}: no such vehicle '
                                 f'file; accepted: a file path or one of {", ".join(vehicle_names())}')
        return path
    if name not in vehicle_names():
        raise ParameterError(f'{where}: parameter \'vehicle_name\' = {name!r} is not a vehicle of '
                             f'{config_dir() / VEHICLES_DIR}; accepted: '
                             f'{", ".join(vehicle_names())} or a path to a vehicle file (*.yaml)')
    return config_path(f'{VEHICLES_DIR}/{name}.yaml')


def load_vehicle(files: Sequence[str | Path] | None = None, node_fqn: str = '/vehicle',
                 vehicle_name: str = 'hummingbird') -> VehicleParams:
    """Vehicle parameters from parameter files (default: the file of ``vehicle_name``)."""
    files = list(files) if files else [vehicle_file(vehicle_name)]
    where = ', '.join(str(f) for f in files)
    return VehicleParams.from_params(params_for_node(files, node_fqn), where)


def load_world(files: Sequence[str | Path] | None = None, node_fqn: str = '/world') -> World:
    files = list(files) if files else [config_path('world.yaml')]
    where = ', '.join(str(f) for f in files)
    return World.from_params(params_for_node(files, node_fqn), where)
