"""A node's parameters as ROS parameters: declared from its node type, described by
their Specs, changed at run time through the core's own check.

A node declares exactly the parameters of its node type (``fmfc_ros.graph.node_types``:
each Spec with its type, range, unit and description; defaults from the package's
parameter files); ``--ros-args`` and params files override them as usual. The ROS
descriptor carries the Spec's range, so a describe-parameters request (``ros2 param
describe``'s; that CLI is not on these machines) returns what the core enforces. A value
is checked once on each path: at start by the core object built from it, at run time by
``validate`` (the node's own: it builds the core again; by default each changed
parameter's Spec).
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from fmfc_ros.graph.node_types import NodeType
from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec, inferred_spec

_KIND_TYPE = {
    'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
    'bool': ParameterType.PARAMETER_BOOL, 'str': ParameterType.PARAMETER_STRING,
    'float[]': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'int[]': ParameterType.PARAMETER_INTEGER_ARRAY,
    'str[]': ParameterType.PARAMETER_STRING_ARRAY,
}
_KIND_PARAMETER_TYPE = {
    'float': Parameter.Type.DOUBLE, 'int': Parameter.Type.INTEGER, 'bool': Parameter.Type.BOOL,
    'str': Parameter.Type.STRING, 'float[]': Parameter.Type.DOUBLE_ARRAY,
    'int[]': Parameter.Type.INTEGER_ARRAY, 'str[]': Parameter.Type.STRING_ARRAY,
}


def descriptor(name: str, spec: Spec, read_only: bool) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, type=_KIND_TYPE[spec.kind], read_only=read_only,
                            description=f'{spec.description}; accepted: {spec.accepted()}')
    if spec.kind == 'float' and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'int' and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
    if spec.choices:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    return d


def plain(value: Any) -> Any:
    """A parameter value as plain Python (arrays as lists)."""
    if hasattr(value, 'tolist'):
        return value.tolist()
    return list(value) if isinstance(value, tuple) else value


def _coerce_override(overrides: dict, name: str, spec: Spec) -> None:
    """Accept integers where a float (array) is declared, as YAML users expect."""
    p = overrides.get(name)
    if p is None:
        return
    if spec.kind == 'float' and p.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(p.value))
    elif spec.kind == 'float[]' and p.type_ == Parameter.Type.INTEGER_ARRAY:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                    [float(v) for v in p.value])


class NodeParameters:
    """The declared parameters of one node (see the module docstring)."""

    def __init__(self, node, node_type: NodeType,
                 validate: Callable[[dict[str, Any]], str | None],
                 apply: Callable[[dict[str, Any]], None]) -> None:
        self._node = node
        self.node_type = node_type
        self.specs = node_type.specs()
        self._validate = validate
        self._apply = apply
        # The vehicle file a ``vehicle_name`` override names gives the vehicle.* defaults.
        vehicle = getattr(node, '_parameter_overrides', {}).get('vehicle_name')
        self._declare(node_type.defaults(node.get_namespace(),
                                         None if vehicle is None else vehicle.value))
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _declare(self, defaults: Mapping[str, Any]) -> None:
        node = self._node
        overrides = getattr(node, '_parameter_overrides', {})
        dynamic = self.node_type.dynamic_parameters()
        blocks = {n: p.value for n, p in overrides.items()
                  if self.node_type.in_block(n) and n not in defaults}
        for name, value in {**defaults, **blocks}.items():
            spec = self.specs.get(name) or inferred_spec(name, value)
            _coerce_override(overrides, name, spec)
            read_only = name not in dynamic
            try:
                if isinstance(value, list) and not value:
                    node.declare_parameter(name, _KIND_PARAMETER_TYPE[spec.kind],
                                           descriptor(name, spec, read_only))
                else:
                    node.declare_parameter(name, value, descriptor(name, spec, read_only))
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                given = overrides[name].value if name in overrides else value
                raise ParameterError(f'parameter {name!r} = {given!r} refused ({exc}); '
                                     f'accepted: {spec.accepted()}') from exc
        unknown = sorted(set(overrides) - set(defaults) - set(blocks) - {'use_sim_time'})
        if unknown:
            node.get_logger().warning(
                'ignoring parameter(s) this node does not have: ' + ', '.join(unknown))

    def values(self) -> dict[str, Any]:
        """Every declared parameter as plain Python values (arrays as lists)."""
        out = {}
        for name, param in self._node._parameters.items():
            value = plain(param.value)
            spec = self.specs.get(name)
            if value is None and spec is not None and spec.kind.endswith('[]'):
                value = []  # declared by type with an empty default
            out[name] = value
        return out

    def check_by_spec(self, changes: Mapping[str, Any], where: str) -> str | None:
        """Why ``changes`` break their Specs, or None (for nodes whose core is not rebuilt)."""
        for name, value in changes.items():
            spec = self.specs.get(name)
            if spec is not None:
                try:
                    spec.check(value, where, name)
                except ParameterError as exc:
                    return str(exc)
        return None

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        reason = self._validate({p.name: plain(p.value) for p in params})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        self._apply({p.name: plain(p.value) for p in params})
