"""ROS messages to YAML and back, from rclpy's own message introspection.

Why: ``ros2 topic echo`` and ``ros2 topic pub`` print and read messages through
``rosidl_runtime_py``, which the PyPI wheels of ROS 2 Jazzy do not ship. These functions give
the same results from what every generated message class carries: its fields in ``.msg``
order (``get_fields_and_field_types``) and their ``rosidl_parser`` types (``SLOT_TYPES``).

* `message_to_dict` / `message_to_yaml`: as rosidl_runtime_py's ``message_to_ordereddict`` /
  ``message_to_yaml``, options included: ``truncate_length`` (arrays, strings and bytes cut to
  that many elements, then ``'...'``), ``no_arr`` (arrays shown as ``'<sequence type: double,
  length: 7>'``), ``no_str`` (``'<string length: <5>>'``), ``flow_style``. The YAML is the
  same text ros2cli prints: one PyYAML dump with the same settings.
* `set_message_fields`: as rosidl_runtime_py's, with ``ros2 topic pub``'s two keywords:
  ``header: auto`` (a std_msgs/Header stamped now, empty frame) and ``now`` for a
  builtin_interfaces/Time. Stricter than rosidl_runtime_py where it would guess: a number
  with a fraction for an integer field, a bool for a number, a list for a scalar or a mapping
  for a non-message field are refused with the field's path, not converted.
"""

from __future__ import annotations

import array
import math
import sys
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import yaml
from builtin_interfaces.msg import Time
from rosidl_parser.definition import (
    AbstractNestedType,
    AbstractString,
    AbstractWString,
    Array,
    BasicType,
    BoundedSequence,
    NamedType,
    NamespacedType,
)
from std_msgs.msg import Header

from saip_tools.record import import_message_class

FLOAT_TYPES = frozenset({'float', 'double', 'long double'})
FLOAT32_MAX = 3.4028234663852886e38
INTEGER_RANGES = {
    'char': (0, 2**8 - 1), 'int8': (-(2**7), 2**7 - 1), 'uint8': (0, 2**8 - 1),
    'int16': (-(2**15), 2**15 - 1), 'uint16': (0, 2**16 - 1),
    'int32': (-(2**31), 2**31 - 1), 'uint32': (0, 2**32 - 1),
    'int64': (-(2**63), 2**63 - 1), 'uint64': (0, 2**64 - 1),
}
TIME_TYPE = 'builtin_interfaces/msg/Time'
HEADER_TYPE = 'std_msgs/msg/Header'
ELLIPSIS = '...'


class MessageFieldError(ValueError):
    """A value does not fit the field it is meant for; the message names the field's path."""


def type_name(slot_type: object) -> str:
    """The element type as rosidl_runtime_py names it in an abbreviated array."""
    if isinstance(slot_type, BasicType):
        return slot_type.typename
    if isinstance(slot_type, AbstractString):
        return 'string'
    if isinstance(slot_type, AbstractWString):
        return 'wstring'
    if isinstance(slot_type, NamedType):
        return slot_type.name
    if isinstance(slot_type, NamespacedType):
        return '/'.join(slot_type.namespaced_name())
    return 'unknown'


def abbreviated(value: object, slot_type: AbstractNestedType) -> str:
    """``--no-arr``'s stand-in for an array: its element type and length."""
    element = type_name(slot_type.value_type)
    if isinstance(slot_type, Array):
        return f'<array type: {element}[{slot_type.size}]>'
    length = len(value)  # type: ignore[arg-type]
    if isinstance(slot_type, BoundedSequence):
        return f'<sequence type: {element}[{slot_type.maximum_size}], length: {length}>'
    return f'<sequence type: {element}, length: {length}>'


def is_message(value: object) -> bool:
    """Whether value is an instance of a generated message class."""
    return hasattr(type(value), 'get_fields_and_field_types')


def message_to_dict(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False,
) -> dict[str, Any]:
    """Fields in .msg order, values as YAML shows them (nested messages as dicts)."""
    options = {'truncate_length': truncate_length, 'no_arr': no_arr, 'no_str': no_str}
    return {
        name: convert_value(getattr(msg, name), slot_type, **options)
        for name, slot_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True)
    }


def convert_value(  # noqa: PLR0911 (one return per kind of value)
    value: Any, slot_type: object | None = None, *, truncate_length: int | None = None,
    no_arr: bool = False, no_str: bool = False,
) -> Any:
    """One field's value for YAML: containers as lists, numpy scalars as Python numbers."""
    options = {'truncate_length': truncate_length, 'no_arr': no_arr, 'no_str': no_str}
    if isinstance(value, bytes):
        text = ''.join(chr(c) for c in value[:truncate_length])
        return text + ELLIPSIS if truncate_length is not None and len(value) > truncate_length \
            else text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + ELLIPSIS
        return value
    if isinstance(value, list | tuple | array.array | np.ndarray):
        if no_arr and isinstance(slot_type, AbstractNestedType):
            return abbreviated(value, slot_type)
        kind = tuple if isinstance(value, tuple) else list
        items = [convert_value(v, **options) for v in value[:truncate_length]]
        if truncate_length is not None and len(value) > truncate_length:
            items.append(ELLIPSIS)
        return kind(items)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bool | int | float):
        return value
    return message_to_dict(value, **options)


def message_to_yaml(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
    no_str: bool = False, flow_style: bool = False,
) -> str:
    """The message as ``ros2 topic echo`` prints it (without the ``---`` separator)."""
    fields = message_to_dict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return yaml.dump(fields, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style, sort_keys=False)


# --- YAML -> message ------------------------------------------------------------------------


def set_message_fields(
    msg: Any, values: Mapping[str, Any], now: Callable[[], Time] | None = None, path: str = '',
) -> None:
    """Set msg's fields from a mapping (parsed YAML); ``now`` gives the stamp of ``auto`` and
    ``now``. Raises MessageFieldError naming the first field that does not fit."""
    if not isinstance(values, Mapping):
        msg_text = f"{path or 'the message'}: expected a mapping of field names, got {values!r}"
        raise MessageFieldError(msg_text)
    fields = dict(zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True))
    for name, value in values.items():
        where = f'{path}.{name}' if path else str(name)
        if name not in fields:
            msg_text = (f"{where}: no such field in {message_type_name(msg)} "
                        f"(fields: {', '.join(fields) or 'none'})")
            raise MessageFieldError(msg_text)
        converted = field_value(value, fields[name], now, where)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as err:
            raise MessageFieldError(f'{where}: {err}') from None


def message_type_name(msg: Any) -> str:
    """'pkg/msg/Name' of a message instance."""
    module = type(msg).__module__.split('.')
    return f'{module[0]}/{module[1]}/{type(msg).__name__}'


def field_value(  # noqa: PLR0911 (one return per kind of field)
    value: Any, slot_type: object, now: Callable[[], Time] | None, where: str,
) -> Any:
    """value converted for a field of slot_type (a rosidl_parser type)."""
    if isinstance(slot_type, NamespacedType):
        name = type_name(slot_type)
        if value == 'now' and name == TIME_TYPE and now is not None:
            return now()
        if value == 'auto' and name == HEADER_TYPE and now is not None:
            return Header(stamp=now())
        sub = import_message_class(name)()
        set_message_fields(sub, value, now, where)
        return sub
    if isinstance(slot_type, AbstractNestedType):
        if not isinstance(value, list):
            raise MessageFieldError(f'{where}: expected a list, got {value!r}')
        check_length(len(value), slot_type, where)
        return [field_value(v, slot_type.value_type, now, f'{where}[{i}]')
                for i, v in enumerate(value)]
    if isinstance(slot_type, AbstractString | AbstractWString):
        if isinstance(value, list | dict) or value is None:
            raise MessageFieldError(f'{where}: expected a string, got {value!r}')
        text = value if isinstance(value, str) else str(value)
        bound = getattr(slot_type, 'maximum_size', None)
        if bound is not None and len(text) > bound:
            raise MessageFieldError(f'{where}: at most {bound} characters, got {len(text)}')
        return text
    if isinstance(slot_type, BasicType) and slot_type.typename == 'octet':
        return octet_value(value, where)
    if isinstance(slot_type, BasicType):
        return basic_value(value, slot_type.typename, where)
    raise MessageFieldError(f'{where}: unsupported field type {slot_type!r}')


def check_length(length: int, slot_type: AbstractNestedType, where: str) -> None:
    """A fixed array needs exactly its size, a bounded sequence at most its bound (rclpy
    checks neither unless ROS_PYTHON_CHECK_FIELDS is set; serializing would fail later)."""
    if isinstance(slot_type, Array) and length != slot_type.size:
        raise MessageFieldError(f'{where}: expected {slot_type.size} elements, got {length}')
    if isinstance(slot_type, BoundedSequence) and length > slot_type.maximum_size:
        raise MessageFieldError(
            f'{where}: at most {slot_type.maximum_size} elements, got {length}')


def basic_value(value: Any, typename: str, where: str) -> bool | int | float:
    """A YAML scalar as a boolean, integer or floating-point field wants it, within the
    type's range."""
    if typename == 'boolean':
        if isinstance(value, bool):
            return value
        raise MessageFieldError(f'{where}: expected true or false, got {value!r}')
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if typename in FLOAT_TYPES and number:
        if typename == 'float' and math.isfinite(value) and abs(value) > FLOAT32_MAX:
            raise MessageFieldError(f'{where}: {value!r} is out of the range of float')
        return float(value)
    if typename in INTEGER_RANGES and number and float(value).is_integer():
        low, high = INTEGER_RANGES[typename]
        if not low <= value <= high:
            raise MessageFieldError(f'{where}: {value!r} is out of {typename} [{low}, {high}]')
        return int(value)
    raise MessageFieldError(f'{where}: expected {typename}, got {value!r}')


def octet_value(value: Any, where: str) -> bytes:
    """A byte field (rclpy holds it as one ``bytes``): a number 0..255, or the one character
    that `convert_value` shows for it."""
    if isinstance(value, str) and len(value) == 1 and ord(value) < 256:
        return bytes([ord(value)])
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 256:
        return bytes([value])
    raise MessageFieldError(f'{where}: expected a byte (0..255), got {value!r}')
