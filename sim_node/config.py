"""The simulator's configuration from the sim_node's parameters, shared by the node and
the in-process engine so both build the same plant."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.rotation import yaw_quaternion
from fmfc_ros.model.samples import NS_PER_S
from fmfc_ros.params.spec import Spec, read_params
from fmfc_ros.model.vehicle import VehicleParams, World
from sim_node.plant import Quadrotor
from sim_node.safety import SAFETY_SPECS, SafetyLimits
from sim_node.scenario import Scenario, scenario_from_params
from sim_node.sensors import OdometryNoise, OdometrySensor

SIM_SPECS = SAFETY_SPECS + (
    Spec('physics_rate_hz', 'float', 'RK4 step rate of the plant', 'Hz', low=1.0, high=1.0e6),
    Spec('initial_position_m', 'float[]', 'start position (at rest); a height at or below the '
         'contact height (ground + vehicle.landing_gear_height_m) starts resting on the ground',
         'm', low=-1.0e4, high=1.0e4, length=3),
    Spec('initial_yaw_rad', 'float', 'start heading', 'rad', low=-10.0, high=10.0),
    Spec('scenario', 'str', 'scenario name from scenarios.names'),
    Spec('odometry_rate_multiplier', 'int', 'odometry (and ground truth) messages per control '
         'period; the controllers act on the one at each control instant', '', low=1, high=1000),
)

@dataclass(frozen=True)
class SimConfig:
    vehicle_name: str
    nominal_vehicle: VehicleParams
    world: World
    scenario: Scenario
    physics_rate_hz: float
    control_period_ns: int
    odometry_period_ns: int
    initial_position_m: tuple[float, float, float]
    initial_yaw_rad: float
    noise: OdometryNoise
    safety: SafetyLimits

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'SimConfig':
        v = read_params(SIM_SPECS, params, where, allow_unknown=True)
        period = control_period_ns(params, where)
        physics_ns = NS_PER_S / v['physics_rate_hz']
        odometry_ns, rest = divmod(period, v['odometry_rate_multiplier'])
        if physics_ns != int(physics_ns) or rest or odometry_ns % int(physics_ns):
            raise ParameterError(
                f'{where}: physics_rate_hz = {v["physics_rate_hz"]} and odometry_rate_multiplier = '
                f'{v["odometry_rate_multiplier"]} must give whole numbers of physics steps per '
                f'odometry period and of odometry periods per control period ({period} ns)')
        return cls(
            vehicle_name=str(params.get('vehicle_name', '')),
            nominal_vehicle=VehicleParams.from_params(params, where),
            world=World.from_params(params, where),
            scenario=scenario_from_params(v['scenario'], params, where),
            physics_rate_hz=v['physics_rate_hz'],
            control_period_ns=period,
            odometry_period_ns=odometry_ns,
            initial_position_m=v['initial_position_m'],
            initial_yaw_rad=v['initial_yaw_rad'],
            noise=OdometryNoise.from_params(params, where),
            safety=SafetyLimits.from_params(params, where),
        )

    def plant_vehicle(self) -> VehicleParams:
        return self.scenario.plant_vehicle(self.nominal_vehicle)

    def build_plant(self) -> Quadrotor:
        return Quadrotor(self.plant_vehicle(), self.world, wind=self.scenario.wind,
                         physics_rate_hz=self.physics_rate_hz,
                         initial_position_m=self.initial_position_m,
                         initial_orientation_wxyz=yaw_quaternion(self.initial_yaw_rad))

    def build_sensor(self) -> OdometrySensor:
        return OdometrySensor(self.noise)

    def warm_up(self) -> None:
        """Compile (or load) the plant's and the sensor's numba kernels before a run."""
        from dataclasses import replace
        plant = self.build_plant()
        hover = self.nominal_vehicle.hover_rotor_speed_rad_s(self.world.gravity_m_s2)
        plant.advance([hover] * plant.rotor_count, self.odometry_period_ns)
        OdometrySensor(replace(self.noise, enabled=True)).measure(plant.state().ground_truth())
