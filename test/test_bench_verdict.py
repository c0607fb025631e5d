"""`make bench`'s verdict (`tools.bench.verdict`): each target judged from its own figure."""

from __future__ import annotations

import copy

import pytest

from tools.bench import TARGETS, verdict

PASSING = {
    "reached_command_mode": True, "command_mode_fraction": 1.0, "state_rate_hz": 999.9,
    "late_fraction": 0.0005, "latency_us": {"p50": 180.0, "p99": 480.0},
    "cpu_percent_total": 55.0,
    "processes": {"lwr_sim": {"rss_growth_mb": 0.0}, "recorder": {"rss_growth_mb": 1.2}},
    "bag": {"joint_states_missing": 0, "commands_without_state": 0,
            "states_without_command": 0},
    "floor": {"latency_us": {"p50": 80.0, "p99": 200.0}},
    "by_hand": {"command_after_start_s": 1.4, "drops": 0},
    "offline": {"real_time_factor": 10.2},
}


def test_a_run_that_meets_every_target_is_judged_so() -> None:
    assert all(verdict(PASSING).values()), verdict(PASSING)


@pytest.mark.parametrize(("path", "value", "target"), [
    (("offline", "real_time_factor"), 9.9, "offline_real_time_factor"),
    (("latency_us", "p50"), 201.0, "latency_p50_vs_floor"),  # 2.51x the floor's 80 µs
    (("bag", "joint_states_missing"), 1, "bag_complete"),
    (("by_hand", "drops"), 1, "by_hand_held"),
])
def test_a_figure_short_of_its_target_fails_that_target_alone(
    path: tuple[str, str], value: float, target: str,
) -> None:
    result = copy.deepcopy(PASSING)
    result[path[0]][path[1]] = value
    failed = [name for name, met in verdict(result).items() if not met]
    assert failed == [target]


def test_a_reference_that_did_not_run_is_not_judged() -> None:
    """``--skip-references``: no floor, no by-hand start, no offline runner."""
    without = {k: v for k, v in PASSING.items() if k not in ("floor", "by_hand", "offline")}
    judged = verdict(without)
    assert all(judged.values())
    assert not {"latency_p50_vs_floor", "by_hand_held", "offline_real_time_factor"} & set(judged)


def test_the_offline_runner_at_exactly_its_target_meets_it() -> None:
    result = copy.deepcopy(PASSING)
    result["offline"]["real_time_factor"] = TARGETS["offline_real_time_factor"]
    assert verdict(result)["offline_real_time_factor"]
