"""Bind a `Schema` to an rclpy node: declare, read overrides, validate every set request.

Declaring from the specs gives ``ros2 param describe`` the unit, range and read-only flag;
rclpy itself enforces the type, read-only and the scalar ranges. Everything else (array
elements, allowed strings, rules across parameters) is checked in the set-parameters
callback, which runs the whole change through `Schema.with_changes`: a bad value is refused
with the schema's reason and nothing changes. An accepted change replaces the snapshot in one
assignment, so a control loop that reads `ParameterBinding.current` once per cycle sees either
the old or the new parameter set, never a mix.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rcl_interfaces.msg import ParameterType as RosType
from rclpy.node import Node
from rclpy.parameter import Parameter

from saip_common.schema import ParameterError, ParamSpec, ParamType, Schema

P = TypeVar("P")

_ROS_TYPE = {
    ParamType.BOOL: RosType.PARAMETER_BOOL,
    ParamType.INTEGER: RosType.PARAMETER_INTEGER,
    ParamType.DOUBLE: RosType.PARAMETER_DOUBLE,
    ParamType.STRING: RosType.PARAMETER_STRING,
    ParamType.DOUBLE_ARRAY: RosType.PARAMETER_DOUBLE_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The rclpy descriptor of one spec: type, unit in the description, range, read-only."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(
        name=spec.name,
        type=_ROS_TYPE[spec.type],
        description=f"{spec.description}{unit}",
        additional_constraints=spec.range_text(),
        read_only=spec.read_only,
    )
    # rclpy checks ranges of scalars only, and has no exclusive bound: the schema does the rest.
    if spec.minimum is not None and spec.maximum is not None and not spec.minimum_exclusive:
        if spec.type is ParamType.DOUBLE:
            d.floating_point_range = [
                FloatingPointRange(from_value=spec.minimum, to_value=spec.maximum, step=0.0)
            ]
        elif spec.type is ParamType.INTEGER:
            d.integer_range = [
                IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)
            ]
    return d


class ParameterBinding(Generic[P]):
    """The node's parameters, declared from a schema; `current` is the validated snapshot.

    Start-up overrides (``--ros-args -p``, ``--params-file``) are validated like any change;
    an invalid start-up set raises ParameterError, so the node refuses to start with a reason.
    ``constraint`` is the node's own rule beyond the schema (e.g. one its link imposes): it
    raises ParameterError for a snapshot the node cannot run with, at start-up or on a change.
    """

    def __init__(
        self, node: Node, schema: Schema[P], constraint: Callable[[P], None] | None = None,
    ) -> None:
        self._node = node
        self._schema = schema
        self._constraint = constraint
        self._names = {s.name for s in schema.specs}
        defaults = schema.as_ros_values(schema.params_cls())
        for spec in schema.specs:
            node.declare_parameter(spec.name, defaults[spec.name], descriptor(spec))
        start = {s.name: _plain(node.get_parameter(s.name).value) for s in schema.specs}
        self.current: P = schema.with_changes(
            schema.params_cls(), start, allow_read_only=True
        )
        if constraint is not None:
            constraint(self.current)
        # Counted around rclpy's own checks (type, range, read-only come before _on_set):
        self.requests = 0  # set requests since start
        self.accepted = 0  # of which accepted
        node.add_pre_set_parameters_callback(self._count_request)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._count_accepted)

    @property
    def rejected(self) -> int:
        """Set requests refused since start, by rclpy's descriptor checks or by the schema."""
        return self.requests - self.accepted

    def _count_request(self, parameters: list[Parameter]) -> list[Parameter]:
        self.requests += 1
        return parameters

    def _count_accepted(self, _parameters: list[Parameter]) -> None:
        if self.accepted < self.requests:  # not a declare_parameter, which bypasses pre-set
            self.accepted += 1

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        changes = {p.name: _plain(p.value) for p in parameters if p.name in self._names}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = self._schema.with_changes(self.current, changes)
            if self._constraint is not None:
                self._constraint(new)
        except ParameterError as exc:
            self._node.get_logger().warning(f"refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.current = new
        return SetParametersResult(successful=True)


def _plain(value: object) -> object:
    """rclpy gives arrays as array.array or numpy arrays; the schema takes sequences."""
    if isinstance(value, list | tuple | str | bool | int | float) or value is None:
        return value
    return list(value)  # type: ignore[call-overload]
