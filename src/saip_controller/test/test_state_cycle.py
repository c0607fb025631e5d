"""The per-state rules shared by the node and the offline runner (`core.state_cycle`): where a
stamp falls in the stream, the held pose of a new session, the parameter swap at the cycle
boundary, an operator's tank refill, and setpoints taken in arrival order."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from saip_controller.core import RobotModel, SaipParameters, SaipTarget
from saip_controller.core.state_cycle import CycleResult, StateCycle

MS = 1_000_000  # [ns]
N = 7
REST = np.array([0.0, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0])
MOVED = REST + np.array([0.2, -0.1, 0.1, -0.2, 0.1, 0.1, 0.1])
TIMEOUT_S = SaipParameters().state_timeout


@pytest.fixture
def cycle(robot_model: RobotModel) -> StateCycle:
    return StateCycle(robot_model, SaipParameters())


def step(cycle: StateCycle, stamp_ns: int, now: float, q: np.ndarray = REST,
         parameters: SaipParameters | None = None) -> CycleResult:
    session = cycle.session(stamp_ns, now, TIMEOUT_S)
    assert not session.out_of_order
    return cycle.step(session, stamp_ns, now, q, np.zeros(N),
                      parameters or cycle.applied)


def test_the_first_state_holds_the_pose_found_then(cycle: StateCycle,
                                                   robot_model: RobotModel) -> None:
    session = cycle.session(5 * MS, 10.0, TIMEOUT_S)
    assert (session.first, session.continuous, session.restarted) == (True, False, False)
    result = step(cycle, 5 * MS, 10.0)
    np.testing.assert_allclose(result.target.H_d0,
                               robot_model.compute(REST, np.zeros(N)).H_t0)
    assert cycle.last_state_time == 10.0


def test_newer_stamps_within_the_timeout_continue_however_long_the_wall_gap(
        cycle: StateCycle) -> None:
    step(cycle, 0, 0.0)
    session = cycle.session(MS, 0.0 + 0.5 * TIMEOUT_S, TIMEOUT_S)
    assert session.continuous and not session.restarted
    step(cycle, MS, 0.5 * TIMEOUT_S)
    paused = cycle.session(2 * MS, 100.0, TIMEOUT_S)  # a paused lockstep simulator
    assert paused.resumed and paused.continuous and not paused.restarted


@pytest.mark.parametrize("stamp_ns", [0, MS // 2, -MS])
def test_a_stamp_not_newer_within_a_live_stream_is_out_of_order(
        cycle: StateCycle, stamp_ns: int) -> None:
    step(cycle, 0, 0.0)
    step(cycle, MS, 0.001)
    session = cycle.session(stamp_ns, 0.002, TIMEOUT_S)
    assert session.out_of_order


def test_after_a_silence_an_old_stamp_is_a_new_session_holding_the_new_pose(
        cycle: StateCycle, robot_model: RobotModel) -> None:
    step(cycle, 0, 0.0)
    step(cycle, MS, 0.001)
    later = 0.001 + 2 * TIMEOUT_S
    session = cycle.session(0, later, TIMEOUT_S)  # a restarted robot counts from zero again
    assert (session.resumed, session.out_of_order, session.restarted) == (True, False, True)
    result = cycle.step(session, 0, later, MOVED, np.zeros(N), cycle.applied)
    np.testing.assert_allclose(result.target.H_d0,
                               robot_model.compute(MOVED, np.zeros(N)).H_t0)


def test_a_stamp_jump_beyond_the_timeout_is_a_new_session(cycle: StateCycle) -> None:
    step(cycle, 0, 0.0)
    jump_ns = round(2 * TIMEOUT_S * 1e9)
    session = cycle.session(jump_ns, 0.001, TIMEOUT_S)
    assert session.restarted and not session.resumed
    assert session.stamp_step_ns == jump_ns


def test_a_parameter_change_takes_effect_at_the_next_step(cycle: StateCycle) -> None:
    step(cycle, 0, 0.0)
    lowered = dataclasses.replace(cycle.applied, e_max=0.5 * cycle.applied.e_max)
    assert step(cycle, MS, 0.001).output.e_max == SaipParameters().e_max
    assert step(cycle, 2 * MS, 0.002, parameters=lowered).output.e_max == lowered.e_max
    assert cycle.applied is lowered


def test_a_tank_refill_applies_at_the_next_step_with_the_initial_energies_applied_then(
    cycle: StateCycle,
) -> None:
    step(cycle, 0, 0.0)
    capped = dataclasses.replace(cycle.applied, tank_energy_max=(1.0,) * N,
                                 tank_energy_initial=(0.5,) * N)
    # a lowered capacity dissipates the energy above it; a new initial energy waits for a refill
    np.testing.assert_array_equal(step(cycle, MS, 0.001, parameters=capped).output.tank_energy,
                                  np.full(N, 1.0))
    cycle.request_tank_reset()
    np.testing.assert_array_equal(step(cycle, 2 * MS, 0.002).output.tank_energy, np.full(N, 0.5))


def test_setpoints_are_taken_in_arrival_order_and_a_new_session_keeps_them(
        cycle: StateCycle, robot_model: RobotModel) -> None:
    step(cycle, 0, 0.0)
    first = SaipTarget(robot_model.compute(MOVED, np.zeros(N)).H_t0)
    second = SaipTarget(robot_model.compute(MOVED + 0.05, np.zeros(N)).H_t0)
    cycle.submit(first)
    cycle.submit(second)
    assert cycle.setpoints_waiting
    assert step(cycle, MS, 0.001).target is second
    assert not cycle.setpoints_waiting
    cycle.submit(first)  # sent while the stream was away: as fresh as any, it takes over
    assert step(cycle, 0, 10.0).target is first
