"""Scenarios of Sec. 5.2: what differs between the real plant and the controllers' model.

A scenario changes the plant only; the controllers and the mixer keep the nominal
vehicle (``config/vehicles/<name>.yaml``). Scenarios are named blocks in
``config/scenarios.yaml`` (``scenarios.<name>.*``), listed in ``scenarios.names``; what a
block leaves out comes from ``scenarios.defaults`` (no payload, scales 1, still air).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from fmfc_ros.params.blocks import block_names, named_block
from fmfc_ros.params.files import config_path, params_for_node
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams
from sim_node.wind import Wind, wind_from_params

SCENARIO_SPECS = (
    Spec('description', 'str', 'one line saying what the scenario tests'),
    Spec('payload_kg', 'float', 'mass carried in addition to the vehicle, at its centre of gravity',
         'kg', low=0.0, high=100.0),
    Spec('thrust_coefficient_scale', 'float', 'true C_f over the nominal C_f', '',
         low=0.0, low_open=True, high=100.0),
    Spec('moment_constant_scale', 'float', 'true C_m over the nominal C_m', '',
         low=0.0, low_open=True, high=100.0),
    Spec('inertia_scale', 'float[]', 'true Jx, Jy, Jz over the nominal ones', '',
         low=0.0, low_open=True, high=100.0, length=3),
)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    payload_kg: float
    thrust_coefficient_scale: float
    moment_constant_scale: float
    inertia_scale: tuple[float, float, float]
    wind: Wind

    def plant_vehicle(self, nominal: VehicleParams) -> VehicleParams:
        """The true vehicle of this scenario, from the controllers' nominal one."""
        return nominal.scaled(
            mass_kg=nominal.mass_kg + self.payload_kg,
            rotor_thrust_coefficients_n_s2=tuple(c * self.thrust_coefficient_scale
                                                 for c in nominal.rotor_thrust_coefficients_n_s2),
            rotor_moment_constants_m=tuple(c * self.moment_constant_scale
                                           for c in nominal.rotor_moment_constants_m),
            inertia_kg_m2=tuple(j * s for j, s in zip(nominal.inertia_kg_m2, self.inertia_scale)),
        )

    def describe(self) -> dict[str, Any]:
        return {'name': self.name, 'description': self.description,
                'payload_kg': self.payload_kg,
                'thrust_coefficient_scale': self.thrust_coefficient_scale,
                'moment_constant_scale': self.moment_constant_scale,
                'inertia_scale': list(self.inertia_scale), 'wind': self.wind.describe()}


def scenario_names(params: Mapping[str, Any], where: str) -> tuple[str, ...]:
    return block_names(params, 'scenarios', where, 'scenario')


def scenario_from_params(name: str, params: Mapping[str, Any], where: str) -> Scenario:
    """Scenario ``name`` from flat parameters holding ``scenarios.names``,
    ``scenarios.<name>.*`` and ``scenarios.defaults.*``."""
    block = named_block(params, 'scenarios', name, where, 'scenario')
    prefix = f'scenarios.{name}.'
    wind_prefix = prefix + 'wind.'
    values = read_params(SCENARIO_SPECS, {k: v for k, v in block.items()
                                          if not k.startswith(wind_prefix)}, where, prefix)
    wind = wind_from_params(block, where, wind_prefix)
    return Scenario(name=name, wind=wind, **values)


def load_scenario(name: str, files: Sequence[str | Path] | None = None,
                  node_fqn: str = '/sim_node') -> Scenario:
    files = list(files) if files else [config_path('scenarios.yaml')]
    where = ', '.join(str(f) for f in files)
    return scenario_from_params(name, params_for_node(files, node_fqn), where)


__all__ = ['SCENARIO_SPECS', 'Scenario', 'scenario_names', 'scenario_from_params', 'load_scenario']
