"""The schema machinery: specs from fields, canonical values, named errors, all-or-nothing."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import pytest

from saip_common import ParameterError, ParamType, Schema, param


class Mode(StrEnum):
    FAST = "fast"
    SAFE = "safe"


@dataclass(frozen=True)
class Example:
    gain: float = param(1.0, ParamType.DOUBLE, "N/m", "A gain.", minimum=0.0,
                        minimum_exclusive=True, maximum=10.0)
    count: int = param(3, ParamType.INTEGER, "", "A count.", minimum=1, maximum=5)
    mode: Mode = param(Mode.SAFE, ParamType.STRING, "", "A mode.", choices=Mode)
    weights: tuple[float, ...] = param((0.5, 0.5), ParamType.DOUBLE_ARRAY, "kg", "Weights.",
                                       length=2, minimum=0.0)
    period: float = param(0.001, ParamType.DOUBLE, "s", "Fixed.", read_only=True)
    enabled: bool = param(True, ParamType.BOOL, "", "A switch.")

    def __post_init__(self) -> None:
        SCHEMA.check(self)


def _weights_sum_to_one(p: Example) -> None:
    if not math.isclose(sum(p.weights), 1.0):
        raise ParameterError("weights", p.weights, "must sum to 1")


SCHEMA: Schema[Example] = Schema(Example, _weights_sum_to_one)


def test_specs_come_from_the_fields_in_order() -> None:
    assert [s.name for s in SCHEMA.specs] == ["gain", "count", "mode", "weights", "period",
                                              "enabled"]
    assert SCHEMA.spec("mode").allowed == ("fast", "safe")
    assert SCHEMA.spec("period").read_only


def test_values_are_made_canonical() -> None:
    p = SCHEMA.from_mapping({"gain": 2, "weights": [0.25, 0.75], "mode": "fast"})
    assert p.gain == 2.0 and isinstance(p.gain, float)
    assert p.weights == (0.25, 0.75)
    assert p.mode is Mode.FAST
    assert SCHEMA.as_ros_values(p)["mode"] == "fast"
    assert SCHEMA.as_ros_values(p)["weights"] == [0.25, 0.75]


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [("gain", 0.0, "must be > 0"), ("gain", 11.0, "must be <= 10"), ("gain", math.nan, "finite"),
     ("gain", "1", "not a number"), ("count", 2.5, "integer"), ("count", True, "integer"),
     ("mode", "slow", "one of"), ("weights", [1.0], "2 elements"),
     ("weights", [-0.5, 1.5], ">= 0"), ("enabled", 1, "bool"), ("nope", 1, "unknown")],
)
def test_bad_values_are_named(name: str, value: object, reason: str) -> None:
    with pytest.raises(ParameterError, match=reason) as info:
        SCHEMA.from_mapping({name: value})
    assert info.value.name == name


def test_changes_are_all_or_nothing_and_read_only_is_kept() -> None:
    p = Example()
    with pytest.raises(ParameterError, match="sum to 1"):
        SCHEMA.with_changes(p, {"gain": 5.0, "weights": [0.5, 0.6]})
    with pytest.raises(ParameterError, match="read-only"):
        SCHEMA.with_changes(p, {"period": 0.002})
    assert SCHEMA.with_changes(p, {"period": 0.002}, allow_read_only=True).period == 0.002
    assert p == Example()


def test_markdown_table_has_a_row_per_parameter_with_yaml_defaults() -> None:
    table = SCHEMA.markdown_table()
    assert table.count("\n| `") == len(SCHEMA.specs)
    assert "| `enabled` | bool | `true` |" in table
    assert "| `mode` | string | `safe` |" in table
    assert "(0, 10]" in table
