"""Building the controllers from a node's parameters (shared by the nodes and the engine)."""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.control.attitude import AttitudeController, AttitudeGains
from fmfc_ros.control.fuzzy_pid import FuzzyPidController
from fmfc_ros.control.model_free import FipdController, IpdController
from fmfc_ros.control.position import PositionController, PositionLoopConfig
from fmfc_ros.paramfile import ParameterError
from fmfc_ros.loop import control_period_ns
from fmfc_ros.samples import seconds
from fmfc_ros.spec import Spec
from fmfc_ros.vehicle import VehicleParams, World

POSITION_CONTROLLERS = {cls.name: cls for cls in (FipdController, IpdController, FuzzyPidController)}
CONTROLLER_TYPE_SPEC = Spec('controller_type', 'str', 'position controller',
                            choices=tuple(POSITION_CONTROLLERS))


def make_position_controller(params: Mapping[str, Any], where: str,
                             controller_type: str | None = None) -> PositionController:
    """The controller named by ``controller_type`` (default: the parameter of that name)."""
    name = controller_type if controller_type is not None else params.get('controller_type')
    if name not in POSITION_CONTROLLERS:
        raise ParameterError(f'{where}: parameter \'controller_type\' = {name!r} is not a known '
                             f'controller; valid: {", ".join(POSITION_CONTROLLERS)}')
    vehicle = VehicleParams.from_params(params, where)
    world = World.from_params(params, where)
    loop = PositionLoopConfig.from_params(params, where, vehicle, world,
                                          seconds(control_period_ns(params, where)))
    return POSITION_CONTROLLERS[name](loop, params, where)


def make_attitude_controller(params: Mapping[str, Any], where: str) -> AttitudeController:
    return AttitudeController(AttitudeGains.from_params(params, where),
                              VehicleParams.from_params(params, where))


def _synthetic_inputs():
    from fmfc_ros.samples import AttitudeThrustCommand, OdometrySample, ReferenceSample
    zero = (0.0, 0.0, 0.0)
    level = (1.0, 0.0, 0.0, 0.0)
    odometry = [OdometrySample(stamp, (0.0, 0.0, 1.0), level, zero, zero)
                for stamp in (0, 10_000_000)]
    return (odometry, ReferenceSample(0, (0.1, -0.1, 1.1), level, zero, zero, zero, zero),
            AttitudeThrustCommand(0, 0.01, 0.01, 0.01, 7.0))


def warm_up_position_controllers(params: Mapping[str, Any], where: str) -> None:
    """Fly every position controller two synthetic steps so that their numba kernels are
    compiled (or loaded from the cache) now, not in the middle of a run where the delay
    would trip an input timeout."""
    odometry, reference, _ = _synthetic_inputs()
    for name in POSITION_CONTROLLERS:
        controller = make_position_controller(params, where, controller_type=name)
        for odom in odometry:
            controller.update(odom, reference)


def warm_up_attitude_controller(params: Mapping[str, Any], where: str) -> None:
    """As ``warm_up_position_controllers``, for the attitude loop."""
    odometry, _, command = _synthetic_inputs()
    make_attitude_controller(params, where).update(odometry[0], command)
