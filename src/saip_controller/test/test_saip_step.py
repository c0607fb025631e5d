"""The SAIP step (Fig. 4.5): composition, modes, limits, tanks on the saturated torque,
determinism, atomic parameter swaps, typed input errors; each test on both forms of the step
(`compiled_step` and the plain one)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import random_configuration

import saip_controller.core
from saip_controller.core import (
    CoStiffness,
    GravityCompensation,
    InputError,
    JointReference,
    RobotModel,
    SaipController,
    SaipParameters,
    SaipTarget,
    apply_changes,
    elastic_wrench,
    feedforward_torque,
    joint_torque,
    potential_energy,
    wrench_to_base,
)

DT = 1e-3
UNLIMITED = {
    "energy_limit_enabled": False,
    "power_limit_enabled": False,
    "tanks_enabled": False,
    "gravity_compensation": "controller",
}


@pytest.fixture(autouse=True, params=(True, False), ids=("compiled", "plain"))
def step_form(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """`SaipController` in this module builds the compiled form, then the plain one."""
    monkeypatch.setitem(globals(), "SaipController", functools.partial(
        saip_controller.core.SaipController, compiled=request.param))


def controller_with(model: RobotModel, **changes: object) -> SaipController:
    return SaipController(model, apply_changes(SaipParameters(), changes))


def nearby_target(model: RobotModel, q: np.ndarray, rng: np.random.Generator) -> SaipTarget:
    return SaipTarget(model.compute(q + 0.1 * rng.normal(size=7), np.zeros(7)).H_t0)


def test_unlimited_step_is_the_control_law_3_18(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """τ = Jᵀ(W⁰)ᵀ − B̄q̇ + Ĉq̇ + Ĝ when no limit, tank or saturation intervenes."""
    ctrl = controller_with(robot_model, **UNLIMITED)
    p = ctrl.parameters
    G_init = CoStiffness.from_stiffness(
        np.diag(p.stiffness_translational), np.diag(p.stiffness_rotational), np.zeros((3, 3))
    )
    for _ in range(10):
        q = random_configuration(rng, robot_model)
        qd = 0.3 * rng.normal(size=7)
        target = nearby_target(robot_model, q, rng)
        out = ctrl.step(q, qd, target, DT)
        s = robot_model.compute(q, qd)
        H_td = np.linalg.inv(target.H_d0) @ s.H_t0
        tau_k = joint_torque(s.J, wrench_to_base(elastic_wrench(H_td, G_init), s.H_t0))
        expected = tau_k - np.array(p.joint_damping) * qd + s.Cqd + s.G
        assert not out.torque_saturated.any()
        np.testing.assert_allclose(out.tau_applied, expected, atol=1e-9)
        np.testing.assert_allclose(out.tau_gravity, s.G)
        assert out.energy_potential_initial == pytest.approx(potential_energy(H_td, G_init).V_P)
        assert out.energy_kinetic == pytest.approx(0.5 * qd @ s.M @ qd)
        assert (out.stiffness_scale, out.damping_scale) == (1.0, 1.0)
        assert out.error_translational == pytest.approx(np.linalg.norm(H_td[:3, 3]))


def test_robot_gravity_mode_leaves_gravity_out_of_the_command(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    q = random_configuration(rng, robot_model)
    qd = 0.3 * rng.normal(size=7)
    target = nearby_target(robot_model, q, rng)
    by_controller = controller_with(robot_model, **UNLIMITED).step(q, qd, target, DT)
    by_robot = controller_with(robot_model, **{**UNLIMITED, "gravity_compensation": "robot"})
    out = by_robot.step(q, qd, target, DT)
    np.testing.assert_allclose(
        by_controller.tau_applied - out.tau_applied, by_controller.tau_gravity, atol=1e-12
    )
    np.testing.assert_array_equal(out.tau_applied, out.tau_tank)
    np.testing.assert_array_equal(out.tau_gravity, 0.0)  # none in the command
    assert out.power_gravity == by_controller.power_gravity  # P_cg, whoever compensates


@pytest.mark.parametrize("gravity", list(GravityCompensation))
def test_at_rest_on_target_only_gravity_is_commanded(
    robot_model: RobotModel, rng: np.random.Generator, gravity: GravityCompensation
) -> None:
    ctrl = controller_with(robot_model, gravity_compensation=gravity)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(q, np.zeros(7)).H_t0)
    out = ctrl.step(q, np.zeros(7), target, DT)
    np.testing.assert_allclose(out.tau_applied, out.tau_gravity, atol=1e-9)
    if gravity is GravityCompensation.ROBOT:
        np.testing.assert_array_equal(out.tau_gravity, 0.0)
    assert (out.stiffness_scale, out.damping_scale) == (1.0, 1.0)
    assert out.energy_total == pytest.approx(0.0, abs=1e-12)
    assert out.error_rotational == pytest.approx(0.0, abs=1e-6)


def test_far_target_scales_the_spring_to_the_energy_limit(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    ctrl = controller_with(robot_model, e_max=2.0)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(-q, np.zeros(7)).H_t0)
    out = ctrl.step(q, 0.2 * rng.normal(size=7), target, DT)
    assert out.energy_potential_initial > 2.0
    assert 0.0 < out.stiffness_scale < 1.0
    assert out.energy_total == pytest.approx(2.0)
    assert out.energy_potential == pytest.approx(out.stiffness_scale * out.energy_potential_initial)


def test_power_limit_raises_damping_until_p_max(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """A fast push along the spring: β > 1 and P_cm = P_max."""
    ctrl = controller_with(robot_model, p_max=1.0, energy_limit_enabled=False)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(-q, np.zeros(7)).H_t0)
    first = ctrl.step(q, np.zeros(7), target, DT)
    qd = 0.5 * first.tau_desired / np.linalg.norm(first.tau_desired)  # along the spring
    out = ctrl.step(q, qd, target, DT)
    assert out.damping_scale > 1.0
    assert out.power_manipulator == pytest.approx(1.0)
    assert out.tau_desired @ qd == pytest.approx(1.0)


def test_saturation_precedes_the_tank_accounting(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """A huge upper-layer torque: the total stays inside the limits, and at the next step the
    tanks book exactly the work of the torque delivered, τ_tank (saturated, then gated),
    over the joints' displacement: ΔH = −τ_tank,k−1 ⊙ (q_k − q_k−1) − ΔD."""
    ctrl = controller_with(robot_model, gravity_compensation="controller")
    limit = ctrl.torque_limit
    np.testing.assert_array_equal(limit, robot_model.limits.effort)
    q = random_configuration(rng, robot_model)
    target = nearby_target(robot_model, q, rng)
    before = ctrl.step(q, np.zeros(7), target, DT)  # the first step books nothing
    np.testing.assert_array_equal(before.tank_energy, ctrl.parameters.tank_energy_initial)
    for _ in range(20):
        q_next = q + 1e-3 * rng.normal(size=7)
        out = ctrl.step(q_next, rng.normal(size=7), target, DT, 1e4 * rng.choice((-1.0, 1.0), 7))
        assert out.torque_saturated.all()
        assert np.all(np.abs(out.tau_applied) <= limit * (1 + 1e-12))
        assert np.all(np.abs(out.tau_tank) <= np.abs(out.tau_desired))
        np.testing.assert_allclose(
            out.tank_energy - before.tank_energy,
            -before.tau_tank * (q_next - q) - (out.tank_dissipated - before.tank_dissipated),
            atol=1e-12,
        )
        q, before = q_next, out


def test_tank_booking_restarts_after_a_reset_or_a_bypass(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """No previous torque after `reset_tanks` or while the tanks were disabled: the next step
    books nothing, however far the arm moved."""
    ctrl = SaipController(robot_model)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(-q, np.zeros(7)).H_t0)  # a strong spring torque
    H0 = np.array(ctrl.parameters.tank_energy_initial)
    assert np.abs(ctrl.step(q, np.zeros(7), target, DT).tau_tank).max() > 1.0
    ctrl.reset_tanks()
    np.testing.assert_array_equal(ctrl.step(q + 0.1, np.zeros(7), target, DT).tank_energy, H0)
    on = ctrl.parameters
    ctrl.set_parameters(apply_changes(on, {"tanks_enabled": False}))
    ctrl.step(q, np.zeros(7), target, DT)
    ctrl.set_parameters(on)
    np.testing.assert_array_equal(ctrl.step(q - 0.1, np.zeros(7), target, DT).tank_energy, H0)
    moved = ctrl.step(q, np.zeros(7), target, DT)  # now the held torque's work is booked
    assert np.abs(moved.tank_energy - H0).max() > 1e-3


def test_robot_model_inverse_inertia_is_the_inverse_of_m(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """M⁻¹ from Pinocchio (the tanks' prediction, `energy_tanks`) is the full symmetric M⁻¹."""
    for _ in range(5):
        s = robot_model.compute(random_configuration(rng, robot_model), rng.normal(size=7))
        np.testing.assert_allclose(s.Minv @ s.M, np.eye(7), atol=1e-9)
        np.testing.assert_array_equal(s.Minv, s.Minv.T)


def test_custom_torque_limits_replace_the_urdf_where_nonzero(robot_model: RobotModel) -> None:
    limits = (10.0, 0.0, 10.0, 0.0, 10.0, 0.0, 10.0)
    ctrl = controller_with(robot_model, torque_limits=limits)
    expected = np.where(np.array(limits) > 0, limits, robot_model.limits.effort)
    np.testing.assert_array_equal(ctrl.torque_limit, expected)


def test_a_torque_limit_above_the_axis_limit_is_capped_at_the_axis(
    robot_model: RobotModel,
) -> None:
    effort = robot_model.limits.effort
    ctrl = controller_with(robot_model, torque_limits=tuple(10.0 * effort))
    np.testing.assert_array_equal(ctrl.torque_limit, effort)


def test_feedforward_goes_through_when_enabled(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    q = random_configuration(rng, robot_model)
    qd = 0.2 * rng.normal(size=7)
    ref = JointReference(q + 0.01, qd, rng.normal(size=7))
    base = robot_model.compute(q, np.zeros(7)).H_t0
    with_ref, without_ref = SaipTarget(base, ref), SaipTarget(base)
    on = controller_with(robot_model, **UNLIMITED, feedforward_enabled=True)
    off = controller_with(robot_model, **UNLIMITED)
    delta = on.step(q, qd, with_ref, DT).tau_desired - off.step(q, qd, with_ref, DT).tau_desired
    s = robot_model.compute(q, qd, derivatives=True)
    np.testing.assert_allclose(delta, feedforward_torque(s, ref), atol=1e-9)
    np.testing.assert_array_equal(
        on.step(q, qd, without_ref, DT).tau_desired, off.step(q, qd, without_ref, DT).tau_desired
    )


def test_step_is_deterministic_and_outputs_are_read_only(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    a, b = SaipController(robot_model), SaipController(robot_model)
    q0 = random_configuration(rng, robot_model)
    target = nearby_target(robot_model, q0, rng)
    for _ in range(50):
        q, qd = q0 + 0.05 * rng.normal(size=7), rng.normal(size=7)
        out_a, out_b = a.step(q, qd, target, DT), b.step(q, qd, target, DT)
        for x, y in zip(out_a, out_b, strict=True):
            np.testing.assert_array_equal(x, y)
    for value in out_a:
        if isinstance(value, np.ndarray):
            with pytest.raises(ValueError, match="read-only"):
                value.flat[0] = 0.0


def test_parameters_swap_between_steps(robot_model: RobotModel, rng: np.random.Generator) -> None:
    ctrl = SaipController(robot_model)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(-q, np.zeros(7)).H_t0)
    before = ctrl.step(q, np.zeros(7), target, DT)
    e_max, p_max = ctrl.parameters.e_max, ctrl.parameters.p_max
    ctrl.set_parameters(apply_changes(ctrl.parameters, {"e_max": 0.5 * e_max, "p_max": 2 * p_max}))
    after = ctrl.step(q, np.zeros(7), target, DT)
    assert after.stiffness_scale == pytest.approx(0.5 * before.stiffness_scale)
    # each output carries the limits of the snapshot its step used, not the newest
    assert (before.e_max, before.p_max) == (e_max, p_max)
    assert (after.e_max, after.p_max) == (0.5 * e_max, 2 * p_max)
    smaller = {"tank_energy_max": (1.0,) * 7, "tank_energy_initial": (0.5,) * 7}
    ctrl.set_parameters(apply_changes(ctrl.parameters, smaller))
    np.testing.assert_array_equal(ctrl.step(q, np.zeros(7), target, DT).tank_energy, 1.0)
    ctrl.reset_tanks()  # the new initial energy applies on reset only
    np.testing.assert_array_equal(ctrl.step(q, np.zeros(7), target, DT).tank_energy, 0.5)
    # tanks disabled: energies frozen
    ctrl.set_parameters(apply_changes(ctrl.parameters, {"tanks_enabled": False}))
    frozen = ctrl.step(q, rng.normal(size=7), target, DT).tank_energy
    np.testing.assert_array_equal(ctrl.step(q, rng.normal(size=7), target, DT).tank_energy, frozen)


def test_bad_inputs_raise_named_errors(robot_model: RobotModel) -> None:
    ctrl = SaipController(robot_model)
    target = SaipTarget(np.eye(4))
    with pytest.raises(InputError, match="'q'"):
        ctrl.step(np.full(7, np.nan), np.zeros(7), target, DT)
    with pytest.raises(InputError, match="'qd'"):
        ctrl.step(np.zeros(7), np.full(7, np.inf), target, DT)
    with pytest.raises(InputError, match="'q'"):
        ctrl.step(np.zeros(6), np.zeros(7), target, DT)
    with pytest.raises(InputError, match="'dt'"):
        ctrl.step(np.zeros(7), np.zeros(7), target, 0.0)
    with pytest.raises(InputError, match="'tau_extra'"):
        ctrl.step(np.zeros(7), np.zeros(7), target, DT, tau_extra=np.zeros(3))
    with pytest.raises(InputError, match="'H_d0'"):
        SaipTarget(2.0 * np.eye(4))
    with pytest.raises(InputError, match="'H_d0'"):
        SaipTarget(np.eye(3))


def test_forgetting_the_last_command_books_nothing_and_keeps_the_energy(
    robot_model: RobotModel,
) -> None:
    controller = SaipController(robot_model, SaipParameters())
    q = np.array([0.0, 0.3, 0.0, 1.2, 0.0, -0.5, 0.0])
    target = SaipTarget(robot_model.compute(q, np.zeros(7)).H_t0)
    far = q + 0.2
    controller.step(far, np.zeros(7), target, 0.001)
    held = controller.step(far, np.zeros(7), target, 0.001).tank_energy.copy()
    controller.forget_last_command()
    # The robot jumped back to q (a restarted simulator): that motion was not the command's.
    jumped = controller.step(q, np.zeros(7), target, 0.001)
    np.testing.assert_array_equal(jumped.tank_energy, held)


@pytest.mark.parametrize("feedforward", [False, True])
def test_outputs_stay_independent_across_steps_and_input_buffers_may_be_reused(
    robot_model: RobotModel, rng: np.random.Generator, feedforward: bool
) -> None:
    """An output keeps its values after later steps and shares no memory with the next one;
    a caller that refills the same q, q̇ buffers in place each cycle (the node's message views)
    gets exactly what fresh arrays give, tank booking included (the step keeps no reference
    to its inputs)."""
    fresh = controller_with(robot_model, feedforward_enabled=feedforward)
    reused = controller_with(robot_model, feedforward_enabled=feedforward)
    q0 = random_configuration(rng, robot_model)
    base = nearby_target(robot_model, q0, rng)
    target = SaipTarget(base.H_d0, JointReference(q0, np.zeros(7), np.zeros(7)))
    q_buf, qd_buf = np.empty(7), np.empty(7)
    kept: list[tuple[object, list[object]]] = []
    for _ in range(6):
        q, qd = q0 + 0.05 * rng.normal(size=7), rng.normal(size=7)
        q_buf[:], qd_buf[:] = q, qd
        out = reused.step(q_buf, qd_buf, target, DT)
        for x, y in zip(out, fresh.step(q.copy(), qd.copy(), target, DT), strict=True):
            np.testing.assert_array_equal(x, y)
        arrays = [x for x in out if isinstance(x, np.ndarray)]
        for earlier, values in kept:
            for x, value in zip(earlier, values, strict=True):  # unchanged by later steps
                np.testing.assert_array_equal(x, value)
            for x in earlier:
                if isinstance(x, np.ndarray):
                    assert not any(np.shares_memory(x, y) for y in arrays)
        kept.append((out, [np.copy(x) if isinstance(x, np.ndarray) else x for x in out]))
    assert np.abs(kept[-1][0].tank_energy - kept[0][0].tank_energy).max() > 1e-6  # booked
