"""The rclpy binding: declared descriptors, validated set requests, one snapshot swap."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from test_schema import SCHEMA, Example, Mode

from saip_common.ros import ParameterBinding
from saip_common.schema import ParameterError


@pytest.fixture
def node() -> Iterator[Node]:
    context = Context()
    rclpy.init(context=context, domain_id=1 + os.getpid() % 100)
    n = Node("binding_test", context=context, start_parameter_services=False,
             parameter_overrides=[Parameter("gain", value=4.0)])
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)


def test_declares_every_parameter_with_its_descriptor(node: Node) -> None:
    binding = ParameterBinding(node, SCHEMA)
    assert binding.current.gain == 4.0  # the start-up override went through the schema
    d = node.describe_parameter("period")
    assert d.read_only and d.type == ParameterType.PARAMETER_DOUBLE and "[s]" in d.description
    gain = node.describe_parameter("gain")
    assert "(0, 10]" in gain.additional_constraints


def test_a_bad_set_is_refused_with_the_reason_and_changes_nothing(node: Node) -> None:
    binding = ParameterBinding(node, SCHEMA)
    before = binding.current
    (result,) = node.set_parameters([Parameter("mode", value="slow")])
    assert not result.successful and "one of" in result.reason
    results = node.set_parameters_atomically([Parameter("gain", value=5.0),
                                              Parameter("weights", value=[0.9, 0.9])])
    assert not results.successful and "sum to 1" in results.reason
    assert binding.current is before and binding.rejected == 2
    assert node.get_parameter("gain").value == 4.0


def test_refusals_by_rclpy_itself_are_counted_too(node: Node) -> None:
    """Type and read-only checks happen in rclpy before the schema sees the request."""
    binding = ParameterBinding(node, SCHEMA)
    (wrong_type,) = node.set_parameters([Parameter("gain", value="high")])
    (read_only,) = node.set_parameters([Parameter("period", value=0.5)])
    (good,) = node.set_parameters([Parameter("gain", value=5.0)])
    assert not wrong_type.successful and not read_only.successful and good.successful
    assert (binding.requests, binding.accepted, binding.rejected) == (3, 1, 2)


def test_a_good_set_swaps_the_whole_snapshot(node: Node) -> None:
    binding = ParameterBinding(node, SCHEMA)
    result = node.set_parameters_atomically([Parameter("gain", value=6.0),
                                             Parameter("mode", value="fast")])
    assert result.successful
    assert (binding.current.gain, binding.current.mode) == (6.0, Mode.FAST)


def _gain_at_most_5(p: Example) -> None:
    if p.gain > 5.0:
        raise ParameterError("gain", p.gain, "this node runs with at most 5")


def test_the_nodes_constraint_refuses_a_change_the_schema_allows(node: Node) -> None:
    binding = ParameterBinding(node, SCHEMA, constraint=_gain_at_most_5)
    before = binding.current
    (result,) = node.set_parameters([Parameter("gain", value=6.0)])
    assert not result.successful and "at most 5" in result.reason
    assert binding.current is before and node.get_parameter("gain").value == 4.0
    (result,) = node.set_parameters([Parameter("gain", value=5.0)])
    assert result.successful and binding.current.gain == 5.0


def test_the_nodes_constraint_holds_at_start_up(node: Node) -> None:
    other = Node("binding_test_start", context=node.context, start_parameter_services=False,
                 parameter_overrides=[Parameter("gain", value=6.0)])
    try:
        with pytest.raises(ParameterError, match="at most 5"):
            ParameterBinding(other, SCHEMA, constraint=_gain_at_most_5)
    finally:
        other.destroy_node()
