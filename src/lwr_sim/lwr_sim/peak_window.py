"""The peak cycle of a window: what a decimated contact topic publishes.

Why: at 1 kHz every published topic costs the simulator's cycle thread tens of µs, so the
contact topics go out every ``contacts_decimation`` cycles (docs/performance.md). A plain
sample would miss a collision's short force peak; the window's peak cycle does not. Every
message is still one real cycle's exact figures (its stamp says which), so the peak force,
the peak power and the energy into the phantom at that moment are kept. No ROS import here.
"""

from __future__ import annotations

import math

from lwr_sim.world import StepResult


def contact_magnitude(result: StepResult) -> tuple[float, float]:
    """What ranks cycles: force on the phantom [N], then on the arm [N]; zero without contact."""
    if result.robot_contacts == 0:
        return (0.0, 0.0)
    fx, fy, fz = result.phantom_wrench[:3]
    arm = result.link_wrenches[:, :3].sum(axis=0)
    return (math.hypot(fx, fy, fz), math.hypot(*arm))


class PeakWindow:
    """The cycle with the largest contact force since the last `take` (the latest offered if
    none had contact). Cycles without contact need not be offered."""

    def __init__(self) -> None:
        self._peak: tuple[int, StepResult] | None = None
        self._magnitude = (0.0, 0.0)

    def offer(self, cycle: int, result: StepResult) -> None:
        """One cycle's result; kept if its contact is at least as strong as the peak's."""
        if result.robot_contacts == 0 and self._magnitude != (0.0, 0.0):
            return  # the common case: no contact now, a real peak already held
        magnitude = contact_magnitude(result)
        if magnitude >= self._magnitude:
            self._peak, self._magnitude = (cycle, result), magnitude

    def take(self) -> tuple[int, StepResult] | None:
        """The window's peak cycle and its result; a new window starts."""
        peak, self._peak, self._magnitude = self._peak, None, (0.0, 0.0)
        return peak
