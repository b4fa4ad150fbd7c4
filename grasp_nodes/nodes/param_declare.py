"""Declare a node's `ParamSchema` (grasp_nodes.core.param_schema) on an rclpy node.

`declare_schema(node, schema, on_set)` is the one way a grasp_nodes node declares parameters:

- each parameter with a ParameterDescriptor: its description (and the source of its default),
  read_only, floating_point_range / integer_range where both bounds are finite and closed
  (rclpy then refuses a value outside before any callback), and the schema's constraint text
  in additional_constraints (open bounds, choices, lengths, rules, which ROS ranges cannot say);
- every value the node starts with (defaults and parameter-file overrides) through the
  schema's validator: a bad one raises ConfigError at start, before the node does anything;
- one on-set-parameters callback that validates every set through the same validator and
  refuses with its message (SetParametersResult(successful=False, reason=...)): a bad value is
  a refused request, never an exception in the executor. Only when every value passed is the
  node's own `on_set` (rules that need the node's state, e.g. "not while a skill runs") asked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec

OnSet = Callable[[Sequence[Parameter]], SetParametersResult]


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter."""
    desc = ParameterDescriptor(description=spec.descriptor_text(), read_only=spec.read_only,
                               additional_constraints=spec.allowed())
    rng = spec.closed_range()
    if rng is not None and not spec.is_array:  # ROS ranges apply to scalars only
        if spec.type == "float":
            desc.floating_point_range = [FloatingPointRange(from_value=rng[0], to_value=rng[1],
                                                            step=0.0)]
        elif spec.type == "int":
            desc.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                               step=1)]
    return desc


def declare_schema(node: Node, schema: ParamSchema, on_set: OnSet | None = None) -> None:
    """Declare `schema` on `node`, validate its start values, validate every later set."""
    for spec in schema:
        node.declare_parameter(spec.name, spec.default, descriptor(spec))
    for spec in schema:  # ConfigError here: the node must not start on a bad value
        spec.check(node.get_parameter(spec.name).value)

    def on_set_parameters(params: list[Parameter]) -> SetParametersResult:
        try:
            for p in params:
                if p.name in schema:  # others (use_sim_time) are rclpy's own
                    schema.validate(p.name, _plain(p.value))
        except (ConfigError, TypeError) as exc:  # TypeError: a value no table foresaw
            return SetParametersResult(successful=False, reason=str(exc))
        return on_set(params) if on_set is not None else SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set_parameters)


def _plain(value: Any) -> Any:
    """rclpy hands array parameters over as array.array / numpy arrays: as a list."""
    if isinstance(value, str | bytes | bool | int | float) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value
