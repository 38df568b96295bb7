"""Building the controllers a node's parameters name (shared by the nodes, the loops and the
engine); the controllers themselves come from ``fmfc_ros.control.registry``."""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.control import registry
from fmfc_ros.params.files import ParameterError
from fmfc_ros.control.position import PositionController, PositionLoopConfig
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.model.samples import seconds
from fmfc_ros.model.vehicle import VehicleParams, World


def make_position_controller(params: Mapping[str, Any], where: str,
                             controller_type: str | None = None, *,
                             period_ns: int | None = None) -> PositionController:
    """The controller named by ``controller_type`` (default: the parameter of that name).
    ``period_ns``: the control period, when the caller has already read it (a loop)."""
    name = controller_type if controller_type is not None else params.get('controller_type')
    cls = registry.position_controller_class(name, where)
    vehicle = VehicleParams.from_params(params, where)
    world = World.from_params(params, where)
    if period_ns is None:
        period_ns = control_period_ns(params, where)
    loop = PositionLoopConfig.from_params(params, where, vehicle, world, seconds(period_ns))
    return cls(loop, params, where)


def make_attitude_controller(params: Mapping[str, Any], where: str,
                             controller_type: str | None = None):
    """The attitude controller named by ``controller_type`` (default: the parameter)."""
    name = controller_type if controller_type is not None else params.get('controller_type')
    return registry.attitude_controller_class(name, where)(params, where)


def _synthetic_inputs():
    from fmfc_ros.model.samples import AttitudeThrustCommand, OdometrySample, ReferenceSample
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
    for name in registry.position_controller_names():
        controller = make_position_controller(params, where, controller_type=name)
        for odom in odometry:
            controller.update(odom, reference)


def warm_up_attitude_controllers(params: Mapping[str, Any], where: str) -> None:
    """As ``warm_up_position_controllers``, for every attitude controller."""
    odometry, _, command = _synthetic_inputs()
    for name in registry.attitude_controller_names():
        if name != params.get('controller_type'):
            try:
                controller = make_attitude_controller(params, where, controller_type=name)
            except ParameterError:
                continue   # a law for other airframes (mav_pid: "+" only): a swap to it is refused
        else:
            controller = make_attitude_controller(params, where, controller_type=name)
        controller.update(odometry[0], command)
