"""FRI link semantics with injected timing: explicit clocks only, no sleeping, no wall time."""

import dataclasses
import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from lwr_sim.fri import (
    CommandVerdict,
    CycleDecision,
    FriError,
    FriLink,
    JointLimits,
    LatencyWindow,
    Mode,
    Quality,
    StopReason,
)
from lwr_sim.sim_parameters import SCHEMA, ParameterError, SimParameters

T = 1e-3  # s, default cycle
LIMITS = JointLimits(
    names=tuple(f"j{i}" for i in range(7)),
    lower=(-2.9, -2.0, -2.9, -2.0, -2.9, -2.0, -2.9),
    upper=(2.9, 2.0, 2.9, 2.0, 2.9, 2.0, 2.9),
    velocity=(1.9, 1.9, 2.2, 2.2, 3.5, 3.2, 3.2),
    effort=(176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0),
)
TAU = np.linspace(1.0, 7.0, 7)

# answer(cycle) -> latency [s] of the answer to that cycle's state, or None for no answer
Remote = Callable[[int], float | None]


class Driver:
    """Plays node and remote controller against one link with a simulated clock."""

    def __init__(self, params: SimParameters | None = None) -> None:
        self.params = params if params is not None else SimParameters()
        self.link = FriLink(self.params, LIMITS)
        self.cycle = 0
        self.decisions: list[CycleDecision] = []

    def run(self, cycles: int, remote: Remote, tau: np.ndarray = TAU,
            qd: np.ndarray | None = None) -> CycleDecision:
        for _ in range(cycles):
            now = self.cycle * T
            self.link.state_sent(self.cycle, now)
            latency = remote(self.cycle)
            if latency is not None and latency < T:
                self.link.on_command(self.cycle, tau, now + latency)
            self.decisions.append(self.link.tick(now + T, qd=qd))
            self.cycle += 1
        return self.decisions[-1]


def perfect(_: int) -> float:
    return 0.1 * T


def silent(_: int) -> None:
    return None


def to_command_mode(driver: Driver) -> None:
    driver.run(1000, perfect)
    assert driver.link.mode is Mode.COMMAND


def test_starts_in_monitor_mode_braking() -> None:
    link = FriLink(SimParameters(), LIMITS)
    decision = link.tick(0.0)  # no state sent yet: neither answered nor missed
    assert decision.total_misses == 0
    assert decision.mode is Mode.MONITOR
    assert decision.braking
    assert decision.reason is StopReason.STARTUP
    assert decision.quality is Quality.UNACCEPTABLE
    np.testing.assert_array_equal(decision.tau, 0.0)


def test_command_mode_entered_only_after_good_timing_for_a_while() -> None:
    params = SimParameters()
    driver = Driver(params)
    driver.run(1000, perfect)
    entered = next(d.cycle for d in driver.decisions if d.mode is Mode.COMMAND)
    # quality must first reach OK (answer rate over the full window), then hold for the
    # configured number of cycles
    ok_from = next(d.cycle for d in driver.decisions if d.quality >= Quality.OK)
    assert entered == ok_from + params.command_mode_entry_cycles - 1
    first = driver.decisions[entered]
    assert first.mode_changed and not first.braking and first.reason is StopReason.NONE
    np.testing.assert_array_equal(first.tau, TAU)
    assert driver.decisions[-1].quality is Quality.PERFECT


def test_silent_controller_reaches_safe_state_within_configured_misses() -> None:
    params = SimParameters(max_consecutive_misses=7)
    driver = Driver(params)
    to_command_mode(driver)
    start = len(driver.decisions)
    driver.run(20, silent)
    after = driver.decisions[start:]
    stop = next(i for i, d in enumerate(after) if d.mode is Mode.MONITOR)
    assert stop == params.max_consecutive_misses - 1  # the 7th missed cycle stops the arm
    assert all(d.bridged and not d.braking for d in after[:stop])
    assert after[stop].braking and after[stop].mode_changed
    assert after[stop].reason is StopReason.COMMAND_TIMEOUT
    np.testing.assert_array_equal(after[stop].tau, 0.0)
    status = driver.link.status()
    assert status.mode is Mode.MONITOR and status.faults == 1
    assert "7 consecutive missed cycles" in status.last_fault


def test_single_miss_is_bridged_by_holding_the_last_command() -> None:
    driver = Driver()
    to_command_mode(driver)
    driver.run(1, perfect, tau=2.0 * TAU)
    miss = driver.run(1, silent, tau=5.0 * TAU)
    assert miss.mode is Mode.COMMAND and miss.bridged and not miss.answered
    np.testing.assert_array_equal(miss.tau, 2.0 * TAU)
    back = driver.run(1, perfect, tau=3.0 * TAU)
    assert back.answered and not back.bridged and back.consecutive_misses == 0
    np.testing.assert_array_equal(back.tau, 3.0 * TAU)
    assert driver.link.status().bridged == 1


def test_reenters_command_mode_after_good_timing_again() -> None:
    params = SimParameters(max_consecutive_misses=3)
    driver = Driver(params)
    to_command_mode(driver)
    driver.run(5, silent)
    assert driver.link.mode is Mode.MONITOR
    driver.run(1000, perfect)
    assert driver.link.mode is Mode.COMMAND
    assert driver.link.status().faults == 1


@pytest.mark.parametrize(
    ("latency_fraction", "expected"),
    [(0.1, Quality.PERFECT), (0.45, Quality.OK), (0.75, Quality.BAD),
     (0.95, Quality.UNACCEPTABLE)],
)
def test_quality_follows_injected_latency(latency_fraction: float, expected: Quality) -> None:
    driver = Driver()
    decision = driver.run(300, lambda _: latency_fraction * T)
    assert decision.quality is expected
    status = driver.link.status()
    assert status.latency_p50 == pytest.approx(latency_fraction * T)
    assert status.jitter == pytest.approx(0.0, abs=1e-12)


def test_status_gives_the_windows_latency_percentiles() -> None:
    """p50, p99 and max of the last window's answered latencies (numpy's inverted-CDF
    percentile: the nearest rank); missed cycles have none."""
    latencies = np.random.default_rng(3).uniform(0.05, 0.9, 300) * T
    driver = Driver()
    driver.run(300, lambda c: None if c % 7 == 0 else float(latencies[c]))
    window = [latencies[c] for c in range(200, 300) if c % 7]
    status = driver.link.status()
    assert [status.latency_p50, status.latency_p99, status.latency_max] == pytest.approx(
        list(np.percentile(window, [50, 99, 100], method="inverted_cdf")), rel=1e-12)


@pytest.mark.parametrize(
    ("miss_every", "expected"),
    [(1000, Quality.PERFECT), (25, Quality.OK), (10, Quality.BAD), (3, Quality.UNACCEPTABLE)],
)
def test_quality_follows_injected_misses(miss_every: int, expected: Quality) -> None:
    driver = Driver()
    decision = driver.run(300, lambda k: None if k % miss_every == 0 else 0.1 * T)
    assert decision.quality is expected
    assert driver.link.status().miss_rate == pytest.approx(
        1.0 - driver.link.status().answer_rate, abs=1e-12)


def test_quality_follows_injected_jitter() -> None:
    driver = Driver()
    decision = driver.run(300, lambda k: (0.05 if k % 2 else 0.55) * T)  # std 0.25 cycle
    assert decision.quality is Quality.BAD
    assert driver.link.status().jitter == pytest.approx(0.25 * T, rel=1e-6)


def test_unacceptable_quality_forces_monitor_mode() -> None:
    driver = Driver(SimParameters(max_consecutive_misses=1000))
    to_command_mode(driver)
    driver.run(200, lambda k: None if k % 2 else 0.1 * T)  # half the answers missing
    assert driver.link.mode is Mode.MONITOR
    assert driver.link.status().reason is StopReason.QUALITY


def test_late_answer_counts_as_miss_but_its_latency_is_recorded() -> None:
    driver = Driver()
    to_command_mode(driver)
    link = driver.link
    link.state_sent("late", driver.cycle * T)
    decision = link.tick((driver.cycle + 1) * T)
    assert decision.bridged
    before = link.status()
    verdict = link.on_command("late", TAU, (driver.cycle + 1.5) * T)
    assert verdict is CommandVerdict.LATE
    status = link.status()
    assert status.late == 1
    assert status.latency_max == pytest.approx(1.5 * T)
    # a miss already: it does not count again in the latency mean and jitter of the quality
    assert (status.latency_mean, status.jitter) == (before.latency_mean, before.jitter)


def test_answer_seen_a_cycle_after_its_state_is_late_even_before_the_tick() -> None:
    """A simulator stalled past its deadline takes the answer before it closes the cycle: the
    answer is still a cycle late, a miss bridged by the held command, not an in-time one whose
    milliseconds would count into the quality's latency mean and jitter."""
    driver = Driver()
    to_command_mode(driver)
    link = driver.link
    before = link.status()
    link.state_sent("stalled", driver.cycle * T)
    verdict = link.on_command("stalled", TAU, (driver.cycle + 1.2) * T)
    assert verdict is CommandVerdict.LATE
    decision = link.tick((driver.cycle + 1.3) * T)
    assert (decision.answered, decision.bridged) == (False, True)
    status = link.status()
    assert (status.late, status.total_misses) == (before.late + 1, before.total_misses + 1)
    assert status.latency_max == pytest.approx(1.2 * T)
    assert (status.latency_mean, status.jitter) == (before.latency_mean, before.jitter)


def test_saturation_at_axis_effort_limits() -> None:
    driver = Driver()
    to_command_mode(driver)
    too_big = np.array([500.0, -500.0, 50.0, -150.0, 0.0, 39.0, -1000.0])
    decision = driver.run(1, perfect, tau=too_big)
    effort = np.array(LIMITS.effort)
    np.testing.assert_array_equal(decision.tau, np.clip(too_big, -effort, effort))
    assert decision.saturated
    assert driver.link.status().saturated == 1


@pytest.mark.parametrize("bad", [[1.0] * 6, [1.0] * 8, [np.nan] + [0.0] * 6,
                                 [np.inf] + [0.0] * 6])
def test_bad_commands_are_rejected_and_counted(bad: list[float]) -> None:
    link = FriLink(SimParameters(), LIMITS)
    link.state_sent(0, 0.0)
    assert link.on_command(0, bad, 0.0001) is CommandVerdict.REJECTED
    assert link.tick(T).answered is False
    assert link.status().rejected == 1


def test_unknown_and_duplicate_answers() -> None:
    link = FriLink(SimParameters(), LIMITS)
    link.state_sent(0, 0.0)
    assert link.on_command(99, TAU, 0.0001) is CommandVerdict.UNKNOWN_STAMP
    assert link.on_command(0, TAU, 0.0001) is CommandVerdict.ACCEPTED
    assert link.on_command(0, TAU, 0.0002) is CommandVerdict.DUPLICATE
    with pytest.raises(FriError, match="already sent"):
        link.state_sent(0, T)


def test_repeat_after_an_early_close_is_a_duplicate_until_the_next_state() -> None:
    """The node closes a cycle as soon as its answer is in; a repeat of that answer before the
    next state goes out came in time (a duplicate), one after it came late."""
    link = FriLink(SimParameters(), LIMITS)
    link.state_sent(0, 0.0)
    assert link.on_command(0, TAU, 0.0003) is CommandVerdict.ACCEPTED
    assert link.tick(0.0003).answered
    assert link.on_command(0, TAU, 0.0005) is CommandVerdict.DUPLICATE
    link.state_sent(1, T)
    assert link.on_command(0, TAU, T + 0.0001) is CommandVerdict.LATE
    s = link.status()
    assert (s.duplicates, s.late) == (1, 1)


def test_a_missed_cycle_leaves_no_stamp_to_duplicate() -> None:
    link = FriLink(SimParameters(), LIMITS)
    link.state_sent(0, 0.0)
    assert not link.tick(T).answered
    assert link.on_command(0, TAU, T + 0.0001) is CommandVerdict.LATE


def test_velocity_limit_violation_forces_safe_state() -> None:
    driver = Driver()
    to_command_mode(driver)
    qd = np.zeros(7)
    qd[3] = 1.01 * LIMITS.velocity[3]
    decision = driver.run(1, perfect, qd=qd)
    assert decision.mode is Mode.MONITOR and decision.braking
    assert decision.reason is StopReason.VELOCITY_LIMIT
    assert "j3" in driver.link.status().last_fault


def test_position_limit_only_when_moving_further_out() -> None:
    driver = Driver()
    to_command_mode(driver)
    q = np.zeros(7)
    q[1] = LIMITS.upper[1] + 0.01
    inward = np.zeros(7)
    inward[1] = -0.1
    decision = driver.link.tick(driver.cycle * T, q=q, qd=inward)
    assert decision.mode is Mode.COMMAND  # bridged, moving back into the range
    decision = driver.link.tick((driver.cycle + 1) * T, q=q, qd=-inward)
    assert decision.reason is StopReason.POSITION_LIMIT and decision.braking


def test_decision_arrays_are_read_only() -> None:
    driver = Driver()
    to_command_mode(driver)
    with pytest.raises(ValueError, match="read-only"):
        driver.decisions[-1].tau[0] = 0.0


def test_joint_limits_validation() -> None:
    with pytest.raises(FriError, match="effort"):
        JointLimits(names=("a",), lower=(-1.0,), upper=(1.0,), velocity=(1.0,), effort=(1.0, 2.0))
    with pytest.raises(FriError, match="lower < upper"):
        JointLimits(names=("a",), lower=(1.0,), upper=(-1.0,), velocity=(1.0,), effort=(1.0,))


# --- the parameter schema the link (and the node) are configured from ---------------------


def test_every_field_has_a_spec_with_unit_and_description() -> None:
    names = [spec.name for spec in SCHEMA.specs]
    assert names == [f.name for f in dataclasses.fields(SimParameters)]
    for spec in SCHEMA.specs:
        assert spec.description
        assert spec.validate(spec.default) == getattr(SimParameters(), spec.name)
    assert SCHEMA.spec("cycle_time").unit == "s"


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [("cycle_time", 0.0005, ">= 0.001 s"), ("cycle_time", 0.2, "<= 0.1 s"),
     ("physics_substeps", 1.5, "integer"), ("clock_mode", "fast", "one of"),
     ("joint_damping", (0.0,) * 6, "7 elements"), ("joint_friction", (-1.0,) * 7, ">= 0"),
     ("gravity_by_robot", 1, "bool"), ("initial_joint_positions", (np.nan,) * 7, "finite"),
     ("no_such_parameter", 1, "unknown")],
)
def test_parameter_errors_name_parameter_value_and_reason(name: str, value: object,
                                                          reason: str) -> None:
    with pytest.raises(ParameterError, match=reason) as info:
        SimParameters.from_mapping({name: value})
    assert info.value.name == name
    assert name in str(info.value)


def test_quality_thresholds_must_be_ordered() -> None:
    with pytest.raises(ParameterError, match="answer_rate_perfect >= answer_rate_ok"):
        SimParameters(answer_rate_ok=0.999)


def test_read_only_parameters_cannot_change_at_run_time() -> None:
    params = SimParameters()
    with pytest.raises(ParameterError, match="read-only"):
        SCHEMA.with_changes(params, {"max_consecutive_misses": 3})
    changed = SCHEMA.with_changes(params, {"lockstep_timeout": 0.5})
    assert changed.lockstep_timeout == 0.5 and params.lockstep_timeout == 1.0


def test_core_modules_do_not_import_ros() -> None:
    script = ("import sys\n"
              "import lwr_sim.fri, lwr_sim.render, lwr_sim.scene, lwr_sim.sim_parameters\n"
              "import lwr_sim.world\n"
              "sys.exit(int('rclpy' in sys.modules))\n")
    package_root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(package_root), *sys.path]))
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_window_sums_equal_a_pass_over_the_window() -> None:
    """The running latency sums (O(1) a cycle) give numpy's mean and std of the window's
    in-time answers."""

    rng = np.random.default_rng(7)
    window = LatencyWindow(10)
    for _ in range(2000):
        slot = int(rng.integers(10))
        in_time = bool(rng.random() < 0.7)
        window.set_latency(slot, math.nan if rng.random() < 0.2 else rng.uniform(0.0, 2e-3),
                           in_time=in_time)
        window.set_in_time(slot, in_time)
        finite = np.array([v for v, t in zip(window.latency, window.in_time, strict=True)
                           if t and not math.isnan(v)])
        mean, jitter = window.mean_and_jitter()
        assert window.answered == sum(window.in_time)
        if finite.size:
            assert mean == pytest.approx(finite.mean(), abs=1e-9)
            assert jitter == pytest.approx(finite.std(), abs=1e-9)
        else:
            assert math.isinf(mean) and math.isinf(jitter)
