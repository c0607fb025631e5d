"""Joint arrays by name: the one rule of the controller, the simulator and the FRI bridge."""

import numpy as np
import pytest

from saip_common.joint_order import JointNamesError, JointOrder

NAMES = ("a1", "a2", "a3")


def test_the_robots_order_needs_no_index_and_gives_the_values_as_they_are() -> None:
    order = JointOrder(NAMES)
    assert order.index(list(NAMES)) is None
    values = np.array([1.0, 2.0, 3.0])
    assert order.values(NAMES, values) is values


def test_another_order_is_matched_by_name() -> None:
    order = JointOrder(NAMES)
    np.testing.assert_array_equal(order.index(("a3", "a1", "a2")), [1, 2, 0])
    np.testing.assert_array_equal(order.values(("a3", "a1", "a2"), [30.0, 10.0, 20.0]),
                                  [10.0, 20.0, 30.0])


@pytest.mark.parametrize(("names", "values", "reason"), [
    (("a1", "a2", "x"), [0.0] * 3, "are not"),
    (("a1", "a1", "a2"), [0.0] * 3, "are not"),  # a joint named twice, another missing
    (("a1", "a2"), [0.0] * 2, "are not"),
    (NAMES, [0.0] * 2, "3 joint names but 2 values"),
    (("a2", "a1", "a3"), [0.0] * 4, "3 joint names but 4 values"),
])
def test_names_that_are_not_the_robots_or_a_count_that_is_not_theirs_are_refused(
    names: tuple[str, ...], values: list[float], reason: str,
) -> None:
    with pytest.raises(JointNamesError, match=reason):
        JointOrder(NAMES).values(names, values)
