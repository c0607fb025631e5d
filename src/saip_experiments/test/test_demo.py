"""The real-time demo says when its figures are of a partly braked run."""

from __future__ import annotations

from saip_experiments.demo import COMMAND_MODE_HELD, braked_run_warning


def test_a_demo_that_held_command_mode_gives_no_warning() -> None:
    assert braked_run_warning({"command_mode_fraction": 1.0, "missed_cycles": 3}) is None
    assert braked_run_warning({"command_mode_fraction": COMMAND_MODE_HELD,
                               "missed_cycles": 11}) is None


def test_a_partly_braked_demo_says_so_and_how_to_get_the_scenarios_figures() -> None:
    warning = braked_run_warning({"command_mode_fraction": 0.7491, "missed_cycles": 2557})
    assert warning is not None
    assert "25.1% of the cycles (2557 missed)" in warning
    assert "--clock lockstep" in warning and "make demo LOCKSTEP=1" in warning


def test_a_demo_that_never_entered_command_mode_warns_too() -> None:
    warning = braked_run_warning({"command_mode_fraction": None, "missed_cycles": 16000})
    assert warning is not None and "100.0% of the cycles" in warning
