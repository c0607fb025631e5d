"""The SAIP step in closed loop with a Pinocchio forward-dynamics plant at 1 kHz: the energy
and power limits hold, the arm settles, the tanks balance, a faulty upper layer is bounded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from closed_loop import Plant, Run, simulate

from saip_controller.core import (
    GravityCompensation,
    RobotModel,
    SaipController,
    SaipParameters,
    SaipTarget,
    apply_changes,
)

DT = 1e-3
Q_START = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
Q_FAR = np.array([1.4, 0.2, 0.3, -0.5, 0.2, 0.4, 0.0])  # tool ~0.95 m away
Q_NEAR = Q_START + np.array([0.2, -0.15, 0.1, 0.2, -0.1, 0.15, 0.1])  # ~0.24 m, 0.29 rad
ENERGY_TOLERANCE = 0.02
"""E_tot is limited at the samples from the sampled T_K; within a 1 ms period the arm keeps
moving under a held torque, so E_tot may exceed E_max by a little: 2 % is allowed."""
BIG_TANKS = {"tank_energy_initial": (20.0,) * 7, "tank_energy_max": (50.0,) * 7}
WRIST_DAMPED = (10.0, 10.0, 5.0, 5.0, 2.0, 2.0, 2.0)
"""Joint damping [N·m·s/rad] with the wrist damped for its rotor inertia (A5, A6: about
0.25 kg·m²): the default 1 and 0.1 were sized for the bare links (A6: 1e-4 kg·m²) and leave
the wrist swinging for tens of seconds (decay time 2 I_a / b = 5 s on A6)."""


def run(
    model: RobotModel,
    urdf_path: Path,
    q_target: np.ndarray,
    duration: float,
    changes: dict[str, object],
    tau_extra=None,
    substeps: int = 1,
) -> Run:
    params = apply_changes(SaipParameters(), changes)
    target = SaipTarget(model.compute(q_target, np.zeros(7)).H_t0)
    plant = Plant(urdf_path, params.gravity_compensation, substeps, model.armature)
    return simulate(SaipController(model, params), plant, Q_START, target, duration, DT, tau_extra)


def test_far_step_keeps_the_total_energy_below_e_max(
    robot_model: RobotModel, urdf_path: Path
) -> None:
    common = {**BIG_TANKS, "e_max": 3.0, "power_limit_enabled": False}
    limited = run(robot_model, urdf_path, Q_FAR, 1.5, common)
    assert limited.outputs[0].energy_potential_initial > 100.0  # the step holds far more
    assert limited.series("energy_total").max() <= 3.0 * (1.0 + ENERGY_TOLERANCE)
    assert limited.series("stiffness_scale").min() < 0.05
    free = run(robot_model, urdf_path, Q_FAR, 1.5, {**common, "energy_limit_enabled": False})
    assert free.series("energy_kinetic").max() > 3.0 * 3.0


def test_power_from_the_controller_stays_below_p_max(
    robot_model: RobotModel, urdf_path: Path
) -> None:
    r = run(robot_model, urdf_path, Q_FAR, 1.5, {**BIG_TANKS, "e_max": 10.0, "p_max": 2.0})
    saturated = r.series("torque_saturated").any(axis=1)
    assert not saturated.all()
    assert r.series("power_manipulator").max() <= 2.0 * (1.0 + 1e-9)
    assert r.series("damping_scale").max() > 1.0
    applied_power = np.einsum("ij,ij->i", r.series("tau_tank"), r.qd)  # of what was sent
    np.testing.assert_allclose(r.series("power_manipulator"), applied_power, atol=1e-9)
    assert applied_power.max() <= 2.0 * (1.0 + 1e-9)  # saturated cycles included


@pytest.mark.parametrize("gravity", list(GravityCompensation))
def test_arm_settles_at_a_reachable_target(
    robot_model: RobotModel, urdf_path: Path, gravity: GravityCompensation
) -> None:
    r = run(robot_model, urdf_path, Q_NEAR, 3.0,
            {"gravity_compensation": gravity, "joint_damping": WRIST_DAMPED})
    assert r.outputs[0].error_translational > 0.2
    last = r.outputs[-1]
    assert last.error_translational < 1e-3
    assert last.error_rotational < 1e-3
    assert np.abs(r.qd[-1]).max() < 1e-2
    assert last.stiffness_scale == 1.0
    assert not last.tank_depleted.any()


def ledger(r: Run, H0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample k: (work booked by the tanks, real work τ_tank ⊙ Δq of periods 0..k−1),
    each (N, n) [J]. At sample k the tanks have booked the periods before it."""
    booked = H0 - r.series("tank_energy") - r.series("tank_dissipated")
    real = np.vstack((np.zeros(r.work.shape[1]), np.cumsum(r.work, axis=0)[:-1]))
    return booked, real


def assert_passive(r: Run, H0: np.ndarray) -> None:
    """The zero-order-hold ledger is exact (booked = simulated work τ·Δq on every joint, at
    every sample), the tanks never dip below zero (the plant follows the tanks' model), and
    the arm's energy never exceeds what the tanks gave, net of what flowed back.

    The arm's storage is T_K: the plant adds or receives exactly the G(q_k) it subtracts, so
    gravity (compensated outside the tanks) does no net work. Its semi-implicit Euler step
    gains τᵀΔq − ½Δt² q̈ᵀMq̈ < τᵀΔq for constant M, hence the bound without slack."""
    booked, real = ledger(r, H0)
    scale = np.abs(r.work).sum()
    np.testing.assert_allclose(booked, real, rtol=0.0, atol=1e-12 * scale)
    assert r.series("tank_energy").min() >= -1e-12
    spent = booked.sum(axis=1)  # delivered − returned (incl. what full tanks dissipated)
    assert np.all(r.series("energy_kinetic") <= spent + 1e-12 * scale)
    assert r.kinetic_final <= real[-1].sum() + r.work[-1].sum() + 1e-12 * scale


def test_tank_ledger_is_the_real_work_over_a_whole_run(
    robot_model: RobotModel, urdf_path: Path
) -> None:
    r = run(robot_model, urdf_path, Q_NEAR, 2.0, {})
    assert_passive(r, np.array(SaipParameters().tank_energy_initial))


def test_sampled_power_is_the_real_work_when_the_period_resolves_the_dynamics(
    robot_model: RobotModel, urdf_path: Path
) -> None:
    """Σ τ_tank q̇ Δt (sampled) vs the booked Σ τ_tank Δq within 5 % of the energy that flowed
    on joints 1–6 (b_i Δt (M⁻¹)_ii ≪ 1; power limit off, so β = 1): the exact booking only
    departs from the thesis' continuous balance where the period does not resolve the
    dynamics, the wrist of the next test."""
    r = run(robot_model, urdf_path, Q_NEAR, 2.0, {"power_limit_enabled": False})
    tau, qd = r.series("tau_tank"), r.qd
    sampled = (tau * qd).sum(axis=0) * DT
    flowed = np.abs(tau * qd).sum(axis=0) * DT
    assert np.all(np.abs(r.work.sum(axis=0) - sampled)[:6] <= 0.05 * flowed[:6] + 1e-9)


def test_stiff_wrist_loop_is_booked_as_the_work_it_really_does(urdf_path: Path) -> None:
    """With the URDF's links alone (no rotor inertia: M_77 ~ 1e-4 kg·m², a robot with a
    direct-drive wrist) a damping gain β b_7 > 2 M_77/Δt makes the 1 kHz loop chatter: the
    sampled power says energy flows back into tank 7 while the held torque really does
    positive work. The tank books τ_{k−1}·(q_k − q_{k−1}): it pays for the chatter instead of
    being credited for it, and the arm gains nothing for free. (The LWR's wrist rotor,
    0.25 kg·m², keeps its loop far from that gain.)"""
    links = RobotModel(urdf_path, armature=np.zeros(7))
    r = run(links, urdf_path, Q_NEAR, 2.0, {})  # P_max = 5 W drives β up to ~6
    H0 = np.array(SaipParameters().tank_energy_initial)
    sampled = (r.series("tau_tank") * r.qd).sum(axis=0) * DT
    assert sampled[6] < -1.0 < 1.0 < r.work[:, 6].sum()  # the case is exercised
    b_7 = SaipParameters().joint_damping[6]
    Minv_77 = links.compute(Q_START, np.zeros(7)).Minv[6, 6]
    assert r.series("damping_scale").max() * b_7 > 2.0 / (DT * Minv_77)  # unstable gain
    assert r.outputs[-1].tank_energy[6] < H0[6] - 1.0  # tank 7 paid
    assert_passive(r, H0)


def _faulty(stiffness_factor: float) -> dict[str, object]:
    stiff = stiffness_factor * np.array(SaipParameters().stiffness_translational)
    return {
        "stiffness_translational": tuple(stiff),
        "energy_limit_enabled": False,
        "power_limit_enabled": False,
        "tank_energy_initial": (0.5,) * 7,
        "tank_energy_max": (1.0,) * 7,
    }


def _negative_damping(q: np.ndarray, qd: np.ndarray, _: object) -> np.ndarray:
    """An upper layer injecting energy on the four heavy joints."""
    return np.array([5.0, 5.0, 5.0, 5.0, 0.0, 0.0, 0.0]) * qd


TANK_TOTAL = 0.5 * 7


def test_without_tanks_the_faulty_upper_layer_runs_away(
    robot_model: RobotModel, urdf_path: Path
) -> None:
    unguarded = run(
        robot_model, urdf_path, Q_NEAR, 1.0, {**_faulty(1.0), "tanks_enabled": False},
        _negative_damping,
    )
    assert unguarded.series("energy_kinetic").max() > 3.0 * TANK_TOTAL


@pytest.mark.parametrize("substeps", [1, 10])
@pytest.mark.parametrize("stiffness_factor", [1.0, 10.0, 1000.0])
def test_faulty_upper_layer_cannot_exceed_the_tank_energy(
    robot_model: RobotModel, urdf_path: Path, stiffness_factor: float, substeps: int
) -> None:
    """Negative joint damping from an upper layer, stiffness up to ×1000, limits off: the arm
    never holds more than the tanks gave net of what flowed back, so never more than they
    held (no slack: the held torque's self-work is booked and predicted), with one plant
    step per period (κ = 1) or ten (κ ≈ ½, see `energy_tanks`)."""
    r = run(
        robot_model, urdf_path, Q_NEAR, 1.0, _faulty(stiffness_factor), _negative_damping,
        substeps,
    )
    assert_passive(r, np.full(7, 0.5))
    assert r.series("energy_kinetic").max() <= TANK_TOTAL
    assert r.series("tank_depleted").any(axis=0).sum() >= 4  # the tanks did the limiting
