"""The checks of a number, or of a list of numbers, read from a file or a parameter, and of a
vector on the 1 kHz path: once.

Why: the parameter schema (`saip_common.schema`), the scene (`lwr_sim.scene`) and the
scenario files (`saip_experiments.scenario`) each read numbers from YAML or from ROS
parameters. They had three copies of these rules, which differed in their wording and in what
they let through (a YAML ``true`` is a Python int). Each reader still names the field its own way: a
`BadValueError` says only what is wrong, and the reader adds where.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray


class BadValueError(ValueError):
    """What is wrong with a value, without where it came from."""


def finite_number(value: object, *, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a float: a real number (not a bool), finite, and > 0 or >= 0 if asked."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise BadValueError(f"{value!r} is not a number")
    number = float(value)
    if not math.isfinite(number):
        raise BadValueError("must be finite")
    if positive and number <= 0.0:
        raise BadValueError("must be > 0")
    if nonneg and number < 0.0:
        raise BadValueError("must be >= 0")
    return number


def number_items(value: object, length: int | None = None) -> tuple[object, ...]:
    """The items of a list (any sized sequence but a text or a mapping), ``length`` of them if
    given; each item is the caller's to check, under its own index."""
    if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__") \
            or not hasattr(value, "__iter__"):
        raise BadValueError("must be a list of numbers")
    items = tuple(value)  # type: ignore[arg-type]
    if length is not None and len(items) != length:
        raise BadValueError(f"must have {length} elements, got {len(items)}")
    return items


def all_finite(a: NDArray[np.floating]) -> bool:
    """Every element of a float array finite.

    Why not ``np.isfinite(a).all()`` alone: on a 7-vector it costs 2.1 µs, and the 1 kHz path
    checks several a cycle (torques, joint states). Σ a_i² is finite only if every a_i is, in
    0.4 µs; a finite vector whose sum overflows (|a_i| > 1e154) takes the full test (numpy
    warns of the overflow, once per call site)."""
    return (a.ndim == 1 and math.isfinite(a.dot(a))) or bool(np.isfinite(a).all())
