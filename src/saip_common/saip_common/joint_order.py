"""Joint arrays matched by name, never by position.

Why: a message may list a robot's joints in any order (ros2_control's habit), and a copy of
this rule in each node had drifted (one node matched by name, another refused every order but
its own). The controller, the simulator and the FRI bridge use this one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class JointNamesError(ValueError):
    """A message's joint names are not the robot's (another set, or a joint named twice)."""


class JointOrder:
    """Maps a message's joint names onto the robot's order; cached per name list."""

    def __init__(self, robot_names: Sequence[str]) -> None:
        self.names = tuple(robot_names)
        self._cache: dict[tuple[str, ...], np.ndarray | None] = {self.names: None}

    def index(self, names: Sequence[str]) -> np.ndarray | None:
        """Positions in the message of each robot joint; None if it is in the robot's order
        (the usual case: nothing to reorder). JointNamesError if the sets differ."""
        key = tuple(names)
        try:
            return self._cache[key]
        except KeyError:
            pass
        if sorted(key) != sorted(self.names) or len(set(key)) != len(key):
            raise JointNamesError(f"joint names {list(key)} are not {list(self.names)}")
        order = np.array([key.index(name) for name in self.names])
        self._cache[key] = order
        return order

    def values(self, names: Sequence[str], values: Sequence[float] | np.ndarray) -> np.ndarray:
        """``values``, one per name, in the robot's order; JointNamesError if the names are
        not the robot's or their count is not the values'."""
        index = self.index(names)
        if len(values) != len(self.names):
            raise JointNamesError(f"{len(self.names)} joint names but {len(values)} values")
        array = np.asarray(values, dtype=float)
        return array if index is None else array[index]
