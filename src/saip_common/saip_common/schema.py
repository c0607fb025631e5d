"""A node's parameters, declared once: a frozen dataclass whose fields carry their spec.

Each field is made with `param` (default, type, unit, description, bounds, read-only); a
`Schema` over the dataclass derives the specs, validates whole snapshots (per field, then the
schema's cross-parameter rule), applies changes all-or-nothing, and renders the README table.
The rclpy binding (`saip_common.ros`) builds its descriptors from the same specs, so
declaration, validation and documentation cannot drift apart. No ROS import here: the math
cores validate their parameters with this module alone.
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any, Generic, TypeVar

from .values import BadValueError, finite_number, number_items

P = TypeVar("P")
ParameterValue = bool | int | float | str | Enum | tuple[float, ...]


class ParameterError(ValueError):
    """An invalid parameter value; names the parameter, the value and the reason."""

    def __init__(self, name: str, value: object, reason: str) -> None:
        super().__init__(f"parameter {name!r} = {value!r}: {reason}")
        self.name = name
        self.value = value
        self.reason = reason


class ParamType(Enum):
    """Value types, one to one with rclpy's ``ParameterType`` (without ``PARAMETER_``)."""

    BOOL = "bool"
    INTEGER = "integer"
    DOUBLE = "double"
    STRING = "string"
    DOUBLE_ARRAY = "double_array"


@dataclass(frozen=True)
class ParamSpec:
    """Declaration of one parameter: what ``ros2 param describe`` shows and what is enforced.

    ``minimum``/``maximum`` are inclusive bounds of the value (of each element of an array);
    ``minimum_exclusive`` excludes the minimum itself (E_max > 0); ``allowed`` lists the values of
    a string, or ``choices`` names an Enum whose values they are (the snapshot then holds the
    member); ``length`` fixes an array's size (None: any).
    """

    name: str
    type: ParamType
    default: ParameterValue
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    minimum_exclusive: bool = False
    allowed: tuple[str, ...] = ()
    choices: type[Enum] | None = None
    length: int | None = None
    read_only: bool = False

    def __post_init__(self) -> None:
        if self.choices is not None:
            object.__setattr__(self, "allowed", tuple(m.value for m in self.choices))

    def validate(self, value: object) -> ParameterValue:
        """The value in canonical form (ints to float for doubles, lists to tuples).

        Raises:
            ParameterError: wrong type or length, not finite, out of bounds, not allowed.
        """
        if self.type is ParamType.BOOL:
            if not isinstance(value, bool):
                raise ParameterError(self.name, value, "must be a bool")
            return value
        if self.type is ParamType.STRING:
            raw = value.value if isinstance(value, Enum) else value
            if not isinstance(raw, str):
                raise ParameterError(self.name, value, "must be a string")
            if self.allowed and raw not in self.allowed:
                raise ParameterError(self.name, value, f"must be one of {list(self.allowed)}")
            return raw if self.choices is None else self.choices(raw)
        if self.type is ParamType.INTEGER:
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise ParameterError(self.name, value, "must be an integer")
            self._check_bounds(float(value), value)
            return int(value)
        if self.type is ParamType.DOUBLE:
            return self._number(value, value)
        try:
            items = number_items(value, self.length)
        except BadValueError as problem:
            raise ParameterError(self.name, value, str(problem)) from None
        return tuple(self._number(item, value) for item in items)

    def _number(self, element: object, shown: object) -> float:
        try:
            number = finite_number(element)
        except BadValueError as problem:
            raise ParameterError(self.name, shown, str(problem)) from None
        self._check_bounds(number, shown)
        return number

    def _check_bounds(self, number: float, shown: object) -> None:
        unit = f" {self.unit}" if self.unit else ""
        if self.minimum is not None:
            if self.minimum_exclusive and number <= self.minimum:
                raise ParameterError(self.name, shown, f"must be > {self.minimum}{unit}")
            if number < self.minimum:
                raise ParameterError(self.name, shown, f"must be >= {self.minimum}{unit}")
        if self.maximum is not None and number > self.maximum:
            raise ParameterError(self.name, shown, f"must be <= {self.maximum}{unit}")

    def range_text(self) -> str:
        """Bounds, allowed values and length as one short text (README, descriptors)."""
        parts = []
        if self.allowed:
            parts.append(" | ".join(self.allowed))
        if self.minimum is not None or self.maximum is not None:
            lo = "-inf" if self.minimum is None else f"{self.minimum:g}"
            hi = "inf" if self.maximum is None else f"{self.maximum:g}"
            parts.append(f"{'(' if self.minimum_exclusive else '['}{lo}, {hi}]")
        if self.length is not None:
            parts.append(f"{self.length} elements")
        return "; ".join(parts)


def param(
    default: ParameterValue, type: ParamType, unit: str, description: str, **bounds: Any
) -> Any:
    """A dataclass field that carries its `ParamSpec` (the name comes from the field)."""
    return dataclasses.field(
        default=default, metadata={"spec": (type, unit, description, bounds)}
    )


class Schema(Generic[P]):
    """The specs of a frozen parameter dataclass, and validation of its snapshots.

    The dataclass calls `Schema.check` from its ``__post_init__``, so constructing a snapshot
    validates it: an invalid snapshot cannot exist.

    Args:
        params_cls: a frozen dataclass whose fields are all made with `param`.
        cross_check: rule across several parameters; raises ParameterError.
    """

    def __init__(
        self, params_cls: type[P], cross_check: Callable[[P], None] | None = None
    ) -> None:
        self.params_cls = params_cls
        self._cross_check = cross_check
        specs = []
        for f in dataclasses.fields(params_cls):  # type: ignore[arg-type]
            ptype, unit, description, bounds = f.metadata["spec"]
            specs.append(ParamSpec(f.name, ptype, f.default, unit, description, **bounds))
        self.specs: tuple[ParamSpec, ...] = tuple(specs)
        self._by_name = {s.name: s for s in self.specs}

    def spec(self, name: str) -> ParamSpec:
        """The spec of one parameter; ParameterError for an unknown name."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ParameterError(name, None, "unknown parameter") from None

    def check(self, snapshot: P) -> None:
        """Make every field of a snapshot under construction canonical, then check the rules.

        Raises:
            ParameterError: the first bad field, or the cross-parameter rule.
        """
        for s in self.specs:
            object.__setattr__(snapshot, s.name, s.validate(getattr(snapshot, s.name)))
        if self._cross_check is not None:
            self._cross_check(snapshot)

    def from_mapping(self, values: Mapping[str, object]) -> P:
        """Defaults overridden by ``values`` (a YAML dict, start-up overrides); validated."""
        for name, value in values.items():
            if name not in self._by_name:
                raise ParameterError(name, value, "unknown parameter")
        return self.params_cls(**values)

    def with_changes(
        self, snapshot: P, changes: Mapping[str, object], allow_read_only: bool = False
    ) -> P:
        """A new validated snapshot with all ``changes``, or ParameterError and no change."""
        for name, value in changes.items():
            spec = self.spec(name)
            if spec.read_only and not allow_read_only and value != getattr(snapshot, name):
                raise ParameterError(name, value, "read-only: set it at start-up")
        return dataclasses.replace(snapshot, **changes)  # type: ignore[type-var]

    def as_ros_values(self, snapshot: P) -> dict[str, bool | int | float | str | list[float]]:
        """Plain values as rclpy takes them (enums as strings, arrays as lists)."""
        out: dict[str, bool | int | float | str | list[float]] = {}
        for s in self.specs:
            value = getattr(snapshot, s.name)
            if isinstance(value, Enum):
                value = value.value
            out[s.name] = list(value) if isinstance(value, tuple) else value
        return out

    def markdown_table(self) -> str:
        """The README table of every parameter, from the specs."""
        rows = [
            "| name | type | default | unit | range | description |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for s in self.specs:
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            default = default.value if isinstance(default, Enum) else default
            default = str(default).lower() if isinstance(default, bool) else default  # YAML
            flag = " Read-only." if s.read_only else ""
            rows.append(
                f"| `{s.name}` | {s.type.value} | `{default}` | {s.unit} | "
                f"{s.range_text().replace('|', '&#124;')} | {s.description}{flag} |"
            )
        return "\n".join(rows)
