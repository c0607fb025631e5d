"""The parameter schema: one spec per field, validation with named errors, atomic changes."""

from __future__ import annotations

import dataclasses
import math

import pytest

from saip_common import ParamType
from saip_controller.core import (
    N_JOINTS,
    SCHEMA,
    GravityCompensation,
    ParameterError,
    SaipParameters,
    TankMode,
    apply_changes,
)

REQUIRED = {
    "e_max", "p_max", "energy_limit_enabled", "power_limit_enabled", "stiffness_translational",
    "stiffness_rotational", "stiffness_coupling", "joint_damping", "tanks_enabled",
    "tank_energy_initial", "tank_energy_max", "tank_epsilon", "tank_mode",
    "feedforward_enabled", "gravity_compensation", "torque_limits", "control_period",
    "state_timeout", "setpoint_timeout",
}


def test_schema_and_dataclass_declare_the_same_parameters() -> None:
    fields = [f.name for f in dataclasses.fields(SaipParameters) if f.init]
    assert fields == [s.name for s in SCHEMA.specs]
    assert set(fields) >= REQUIRED
    defaults = SCHEMA.as_ros_values(SaipParameters())
    for spec in SCHEMA.specs:
        expected = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        assert defaults[spec.name] == expected
        assert spec.description and (spec.unit or spec.type is not ParamType.DOUBLE)
        if spec.type is ParamType.DOUBLE_ARRAY:
            assert spec.length


def test_defaults_make_a_compliant_lwr_controller() -> None:
    p = SaipParameters()
    assert 500.0 <= min(p.stiffness_translational) <= max(p.stiffness_translational) <= 1000.0
    assert 20.0 <= min(p.stiffness_rotational) <= max(p.stiffness_rotational) <= 50.0
    assert 1.0 <= p.e_max <= 10.0 and 1.0 <= p.p_max <= 10.0
    assert len(p.joint_damping) == N_JOINTS
    assert p.control_period == 0.001 and SCHEMA.spec("control_period").read_only


def test_round_trip_through_plain_values() -> None:
    p = SaipParameters()
    assert apply_changes(SaipParameters(e_max=1.0), SCHEMA.as_ros_values(p)) == p


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("e_max", 0.0, "> 0"),
        ("e_max", math.nan, "must be finite"),
        ("p_max", math.inf, "must be finite"),
        ("p_max", "5", "number"),
        ("energy_limit_enabled", 1, "bool"),
        ("stiffness_translational", (800.0, 800.0), "3 elements"),
        ("stiffness_rotational", (30.0, -1.0, 30.0), ">= 0"),
        ("joint_damping", (1.0,) * 6, "7 elements"),
        ("joint_damping", "1234567", "list of numbers"),
        ("tank_energy_max", (0.0,) * 7, "> 0"),
        ("tank_mode", "soft", "one of"),
        ("gravity_compensation", "nobody", "one of"),
        ("torque_limits", (10.0,) * 3, "7 elements"),
        ("torque_limits", (10.0,) * 6 + (math.nan,), "must be finite"),
        ("state_timeout", 0.0, "> 0"),
        ("setpoint_timeout", -1.0, ">= 0"),
    ],
)
def test_bad_values_raise_named_errors(name: str, value: object, reason: str) -> None:
    with pytest.raises(ParameterError, match=reason) as info:
        apply_changes(SaipParameters(), {name: value})
    assert info.value.name == name
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(info.value.value)
    else:
        assert info.value.value == value


@pytest.mark.parametrize(
    ("changes", "name", "reason"),
    [
        ({"stiffness_coupling": (200.0, 0.0, 0.0)}, "stiffness_coupling", "semidefinite"),
        ({"tank_energy_initial": (6.0,) * 7}, "tank_energy_initial", "> tank_energy_max"),
        ({"tank_epsilon": 2.0}, "tank_epsilon", "< tank_energy_initial"),
        ({"state_timeout": 0.0005}, "state_timeout", "control_period"),
    ],
)
def test_cross_parameter_rules(changes: dict[str, object], name: str, reason: str) -> None:
    with pytest.raises(ParameterError, match=reason) as info:
        apply_changes(SaipParameters(), changes)
    assert info.value.name == name


def test_changes_are_all_or_nothing() -> None:
    p = SaipParameters()
    with pytest.raises(ParameterError, match="p_max"):
        apply_changes(p, {"e_max": 1.0, "p_max": -1.0})
    assert p == SaipParameters()
    q = apply_changes(p, {"e_max": 1, "tank_energy_initial": [1.0] * 7, "tank_epsilon": 0.5})
    assert (q.e_max, q.tank_energy_initial, q.tank_epsilon) == (1.0, (1.0,) * 7, 0.5)
    assert isinstance(q.e_max, float)


def test_unknown_and_read_only_parameters_are_refused() -> None:
    with pytest.raises(ParameterError, match="unknown") as info:
        apply_changes(SaipParameters(), {"e_maximum": 1.0})
    assert info.value.name == "e_maximum"
    with pytest.raises(ParameterError, match="read-only"):
        apply_changes(SaipParameters(), {"control_period": 0.002})
    at_start = apply_changes(SaipParameters(), {"control_period": 0.002}, allow_read_only=True)
    assert at_start.control_period == 0.002
    assert apply_changes(SaipParameters(), {"control_period": 0.001}) == SaipParameters()


@pytest.mark.parametrize("mode", list(TankMode))
@pytest.mark.parametrize("gravity", list(GravityCompensation))
def test_every_enum_value_is_accepted(mode: TankMode, gravity: GravityCompensation) -> None:
    p = apply_changes(SaipParameters(), {"tank_mode": mode.value, "gravity_compensation": gravity})
    assert p.tank_mode is mode and p.gravity_compensation is gravity
    assert SCHEMA.as_ros_values(p)["tank_mode"] == mode.value


def test_markdown_table_lists_every_parameter() -> None:
    table = SCHEMA.markdown_table()
    for spec in SCHEMA.specs:
        assert f"`{spec.name}`" in table
