"""A decimated contact topic keeps the window's peak, never a sample that misses it."""

from __future__ import annotations

import numpy as np
import pytest

from lwr_sim.peak_window import PeakWindow, contact_magnitude
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import StepResult, World


@pytest.fixture(scope="module")
def quiet() -> StepResult:
    return World(SimParameters()).reset()


def touching(r: StepResult, phantom_n: float, arm_n: float = 0.0) -> StepResult:
    links = np.zeros_like(r.link_wrenches)
    links[0, 0] = arm_n
    return r._replace(robot_contacts=1, phantom_wrench=np.array(
        [phantom_n, 0.0, 0.0, 0.0, 0.0, 0.0]), link_wrenches=links)


def test_the_peak_cycle_of_a_window_is_kept_and_a_new_window_starts(quiet: StepResult) -> None:
    window = PeakWindow()
    forces = [0.0, 3.0, 40.0, 5.0, 0.0]
    for cycle, f in enumerate(forces):
        window.offer(cycle, touching(quiet, f) if f else quiet)
    cycle, peak = window.take()
    assert cycle == 2 and contact_magnitude(peak) == (40.0, 0.0)
    assert window.take() is None


def test_without_contact_the_latest_cycle_is_kept(quiet: StepResult) -> None:
    window = PeakWindow()
    for cycle in range(3):
        window.offer(cycle, quiet)
    assert window.take()[0] == 2


def test_arm_contact_ranks_after_phantom_force(quiet: StepResult) -> None:
    window = PeakWindow()
    window.offer(0, touching(quiet, 1.0))
    window.offer(1, touching(quiet, 0.0, arm_n=90.0))  # the arm on the table, phantom free
    assert window.take()[0] == 0
