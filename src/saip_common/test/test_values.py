"""The one check of numbers read from files and parameters (`saip_common.values`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saip_common.values import BadValueError, all_finite, finite_number, number_items


@pytest.mark.parametrize("value", [1, 2.5, -3.0, np.float64(0.25), np.int32(4)])
def test_real_numbers_become_floats(value: object) -> None:
    assert finite_number(value) == float(value)
    assert type(finite_number(value)) is float


@pytest.mark.parametrize(("value", "reason"), [
    (True, "is not a number"), ("1.0", "is not a number"), (None, "is not a number"),
    ([1.0], "is not a number"), (math.nan, "must be finite"), (-math.inf, "must be finite"),
])
def test_what_is_not_a_finite_number_is_refused_with_its_reason(value: object,
                                                                reason: str) -> None:
    with pytest.raises(BadValueError, match=reason):
        finite_number(value)


def test_signs_are_checked_when_asked() -> None:
    assert finite_number(0.0, nonneg=True) == 0.0
    with pytest.raises(BadValueError, match="must be > 0"):
        finite_number(0.0, positive=True)
    with pytest.raises(BadValueError, match="must be >= 0"):
        finite_number(-1e-12, nonneg=True)


@pytest.mark.parametrize("value", [[1.0, 2.0], (1, 2), np.array([1.0, 2.0])])
def test_sized_sequences_give_their_items(value: object) -> None:
    assert number_items(value, 2) == tuple(value)  # type: ignore[arg-type]


@pytest.mark.parametrize(("value", "length", "reason"), [
    ("12", None, "must be a list of numbers"), ({"a": 1}, None, "must be a list of numbers"),
    (3.0, None, "must be a list of numbers"), ([1.0, 2.0], 3, "must have 3 elements, got 2"),
])
def test_what_is_not_a_list_of_the_length_is_refused(value: object, length: int | None,
                                                     reason: str) -> None:
    with pytest.raises(BadValueError, match=reason):
        number_items(value, length)


@pytest.mark.parametrize(("values", "finite"), [
    ([0.0, -1.5, 3.0], True),
    ([1e200, -1e200], True),  # Σ a_i² overflows: the full test decides
    ([], True),
    ([0.0, math.nan], False),
    ([math.inf, 0.0], False),
    ([1e200, -math.inf], False),
    ([[1.0, 2.0], [3.0, math.nan]], False),  # not a vector: the full test
    ([[1.0, 2.0], [3.0, 4.0]], True),
])
@pytest.mark.filterwarnings("ignore:overflow encountered in dot:RuntimeWarning")
def test_all_finite_is_numpys_isfinite_all(values: list, finite: bool) -> None:
    a = np.array(values, dtype=float)
    assert all_finite(a) is finite is bool(np.isfinite(a).all())
