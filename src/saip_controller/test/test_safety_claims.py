"""The README's safety claims, on what the step sends (issue #16), up to every parameter ceiling:
P_max bounds the active power of the torque sent, torque limits and tanks included; the
reported power is the one of the torque sent; E_tot ≤ E_max wherever T_K ≤ E_max; the tanks
book the torque sent. A fixed case reruns the issue's reproduction."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from saip_controller.core import (
    GravityCompensation,
    JointReference,
    JointTrajectoryPlan,
    RobotModel,
    SaipController,
    SaipOutput,
    SaipParameters,
    SaipTarget,
    TankMode,
    TargetFollower,
    apply_changes,
)
from saip_controller.core.parameters import E_MAX_CEILING, P_MAX_CEILING, STIFFNESS_CEILING

DT = 1e-3
N = 7
STEPS = 4  # per example: the later steps book the torque the earlier ones sent
ROUNDING = 1e-12  # relative, of Σ|τ_i q̇_i| or of E_max
POWER_FLOOR = 1e-12  # [W], absolute: below it a power is rounding (vanishing q̇)


def power_tolerance(tau: np.ndarray, qd: np.ndarray) -> float:
    """Rounding of a power τᵀq̇ [W]: relative to the sum of its terms' magnitudes."""
    return ROUNDING * float(np.abs(tau * qd).sum()) + POWER_FLOOR


def check_step(
    out: SaipOutput, qd: np.ndarray, G: np.ndarray, p: SaipParameters, limit: np.ndarray
) -> None:
    """Every claim the README makes about one step's output; G: the model's G(q)."""
    # the command is the active torque plus the gravity compensation it contains
    np.testing.assert_array_equal(out.tau_applied, out.tau_tank + out.tau_gravity)
    G_limited = np.clip(G, -limit, limit)
    if p.gravity_compensation is GravityCompensation.ROBOT:
        np.testing.assert_array_equal(out.tau_gravity, 0.0)
    else:
        np.testing.assert_allclose(out.tau_gravity, G_limited, rtol=1e-12, atol=1e-12)
    # the total torque, gravity included whoever adds it, stays within the limits
    assert np.all(np.abs(out.tau_tank + G_limited) <= limit * (1.0 + ROUNDING))
    # and so does the command sent, also when the robot adds gravity to it
    assert np.all(np.abs(out.tau_applied) <= limit * (1.0 + ROUNDING))
    # the reported power is the one recomputed from the torque sent, gravity excluded
    tau_active = out.tau_applied - out.tau_gravity
    P_applied = float(tau_active.dot(qd))
    tolerance = power_tolerance(tau_active, qd)
    assert out.power_manipulator == pytest.approx(P_applied, rel=0.0, abs=tolerance)
    assert out.power_manipulator_desired == pytest.approx(
        float(out.tau_desired.dot(qd)), rel=0.0, abs=power_tolerance(out.tau_desired, qd))
    assert 0.0 < out.power_scale <= 1.0
    if p.power_limit_enabled:
        assert P_applied <= p.p_max + tolerance
        if out.power_scale < 1.0:  # the clamp acted: the power is at P_max
            assert P_applied == pytest.approx(p.p_max, rel=1e-9, abs=tolerance)
    else:
        assert out.power_scale == 1.0
    # E_tot = T_K + λ max(V_P_init, 0) ≤ E_max wherever T_K ≤ E_max; λ = 0 above
    assert out.energy_total == out.energy_kinetic + out.energy_potential
    assert out.energy_potential == out.stiffness_scale * max(out.energy_potential_initial, 0.0)
    if p.energy_limit_enabled:
        if out.energy_kinetic <= p.e_max:
            assert out.energy_total <= p.e_max * (1.0 + ROUNDING)
        else:
            assert out.stiffness_scale == 0.0


@dataclass(frozen=True)
class Case:
    """One example: parameters, an initial state, a target, inputs above the safety layer."""

    changes: dict[str, object]
    q: np.ndarray
    qd: np.ndarray
    q_target: np.ndarray
    reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    tau_extra: np.ndarray | None


def unit(n: int = N) -> st.SearchStrategy[np.ndarray]:
    """n floats in [0, 1], as an array (scaled to each range by the caller)."""
    return st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n).map(np.array)


def signed(n: int = N) -> st.SearchStrategy[np.ndarray]:
    """n floats in [−1, 1], as an array."""
    return st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n).map(np.array)


def ceiling_or_below(ceiling: float, decades: float = 6.0) -> st.SearchStrategy[float]:
    """Values log-uniform in [10^−decades ceiling, ceiling], the ceiling itself often (the
    claims must hold there too)."""
    return st.one_of(st.just(ceiling), st.floats(-decades, 0.0).map(lambda e: ceiling * 10**e))


@st.composite
def cases(draw: st.DrawFn, model: RobotModel) -> Case:
    """Parameters anywhere inside the schema's ceilings, stiff springs and low torque limits
    favoured (so the limits and the clamp act), states in the URDF ranges up to the velocity
    limits, optional feedforward, upper-layer torque and fault."""
    lo, hi = model.limits.position_lower, model.limits.position_upper
    effort, v_max = model.limits.effort, model.limits.velocity
    k_t = np.array([draw(ceiling_or_below(STIFFNESS_CEILING)) for _ in range(3)])
    k_o = np.array([draw(ceiling_or_below(STIFFNESS_CEILING / 10.0)) for _ in range(3)])
    k_c = draw(signed(3)) * np.sqrt(k_t * k_o) * draw(st.sampled_from((0.0, 1.0)))
    tank_max = np.array([draw(ceiling_or_below(E_MAX_CEILING, 4.0)) for _ in range(N)])
    tank_initial = tank_max * (0.01 + 0.99 * draw(unit()))
    # ε < every initial energy (the schema's rule); the tanks deplete within a few steps
    epsilon = float(tank_initial.min()) * draw(st.floats(0.01, 0.99))
    changes: dict[str, object] = {
        "e_max": draw(ceiling_or_below(E_MAX_CEILING, 4.0)),
        "p_max": draw(ceiling_or_below(P_MAX_CEILING)),
        "energy_limit_enabled": draw(st.booleans()),
        "power_limit_enabled": draw(st.sampled_from((True, True, True, False))),
        "stiffness_translational": tuple(k_t),
        "stiffness_rotational": tuple(k_o),
        "stiffness_coupling": tuple(0.999 * k_c),
        "joint_damping": tuple(200.0 * draw(unit())),
        "tanks_enabled": draw(st.sampled_from((True, True, True, False))),
        "tank_energy_initial": tuple(tank_initial),
        "tank_energy_max": tuple(tank_max),
        "tank_epsilon": epsilon,
        "tank_mode": draw(st.sampled_from(list(TankMode))),
        "feedforward_enabled": draw(st.booleans()),
        "coriolis_compensation_enabled": draw(st.booleans()),
        "gravity_compensation": draw(st.sampled_from(list(GravityCompensation))),
        # 0: the URDF's limit; otherwise down to 1 % of it, so the limits clip often
        "torque_limits": tuple(effort * draw(unit()) * draw(st.sampled_from((0.0, 1.0)))),
        "fault_negative_damping": tuple(50.0 * draw(unit()) * draw(st.sampled_from((0.0, 1.0)))),
    }
    span = lambda: lo + draw(unit()) * (hi - lo)  # noqa: E731 - a configuration in the range
    reference = (span(), v_max * draw(signed()), 10.0 * draw(signed())) if draw(
        st.booleans()) else None
    tau_extra = 2.0 * effort * draw(signed()) if draw(st.booleans()) else None
    return Case(changes, span(), v_max * draw(signed()), span(), reference, tau_extra)


def test_every_claim_holds_on_what_is_sent_up_to_the_ceilings(robot_model: RobotModel) -> None:
    """A few steps of one controller from a random state (the arm moved by q̇Δt between
    them): each output keeps every claim of `check_step`, and each step books exactly the
    work of the active torque the previous one sent, ΔH = −τ_tank,k−1 ⊙ Δq − ΔD. The cases
    where check_step has a limit at work to check each come up in some examples."""
    seen: Counter[str] = Counter()

    @settings(max_examples=300, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(data=st.data())
    def examples(data: st.DataObject) -> None:
        case = data.draw(cases(robot_model))
        p = apply_changes(SaipParameters(), case.changes)
        ctrl = SaipController(robot_model, p)
        reference = None if case.reference is None else JointReference(*case.reference)
        target = SaipTarget(robot_model.compute(case.q_target, np.zeros(N)).H_t0, reference)
        q, qd = case.q, case.qd
        q_last, before = q, None
        for _ in range(STEPS):
            out = ctrl.step(q, qd, target, DT, case.tau_extra)
            check_step(out, qd, robot_model.compute(q, qd).G, p, ctrl.torque_limit)
            for what, happened in (
                ("torque limits clipped", out.torque_saturated.any()),
                ("power clamp acted", p.power_limit_enabled and out.power_scale < 1.0),
                ("a tank at or below ε", out.tank_depleted.any()),
                ("λ < 1", out.stiffness_scale < 1.0),
                ("T_K > E_max", p.energy_limit_enabled and out.energy_kinetic > p.e_max),
                ("V_P_init < 0", out.energy_potential_initial < 0.0),
            ):
                if happened:
                    event(what)  # `--hypothesis-show-statistics` shows how often
                    seen[what] += 1
            if before is not None and p.tanks_enabled:
                np.testing.assert_allclose(
                    out.tank_energy - before.tank_energy,
                    -before.tau_tank * (q - q_last)
                    - (out.tank_dissipated - before.tank_dissipated),
                    rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(before.tank_energy).max())))
            q_last, before = q, out
            q = q + DT * qd

    examples()
    # the branches of check_step that check a limit at work came up (tens of times each)
    missing = [what for what in ("torque limits clipped", "power clamp acted", "T_K > E_max")
               if not seen[what]]
    assert not missing, f"never exercised: {missing} (seen: {dict(seen)})"


def test_issue_16_reproduction_sends_no_more_than_p_max(robot_model: RobotModel) -> None:
    """The issue's case: 3000 fresh controllers at random states (q in the URDF ranges,
    |q̇_i| ≤ 1.5 rad/s, a random target pose), K_t = 20 000 N/m, K_o = 2000 N·m/rad,
    E_max = 100 J, P_max = 5 W, the rest default (gravity by the robot). Before the fix the
    limits clipped about 7 % of the samples and a quarter of those sent more than P_max
    while reporting P_max."""
    p = apply_changes(SaipParameters(), {
        "stiffness_translational": (20_000.0,) * 3, "stiffness_rotational": (2_000.0,) * 3,
        "e_max": 100.0, "p_max": 5.0})
    rng = np.random.default_rng(16)
    lo, hi = robot_model.limits.position_lower, robot_model.limits.position_upper
    clipped = clamped = 0
    for _ in range(3000):
        q, qd = rng.uniform(lo, hi), rng.uniform(-1.5, 1.5, N)
        target = SaipTarget(robot_model.compute(rng.uniform(lo, hi), np.zeros(N)).H_t0)
        out = SaipController(robot_model, p).step(q, qd, target, DT)
        P_applied = float(out.tau_applied.dot(qd))  # gravity by the robot: all of it active
        tolerance = power_tolerance(out.tau_applied, qd)
        assert P_applied <= p.p_max + tolerance
        assert out.power_manipulator == pytest.approx(P_applied, rel=0.0, abs=tolerance)
        check_step(out, qd, robot_model.compute(q, qd).G, p, robot_model.limits.effort)
        clipped += bool(out.torque_saturated.any())
        clamped += out.power_scale < 1.0
    assert clipped > 100  # the limits did clip: the case is exercised
    assert clamped > 10  # and the clamp had to act


def test_a_negative_spring_potential_offsets_no_kinetic_energy(robot_model: RobotModel) -> None:
    """With coupling stiffness V_P_init < 0 is possible far from the rest pose (here about −19 J).
    It is counted as 0: E_tot = T_K + λ·0 ≥ T_K, the spring stays on while T_K ≤ E_max and is
    off (λ = 0) once T_K > E_max. (Counted as it is, T_K + V_P_init ≤ E_max kept λ = 1 up to
    T_K = E_max + |V_P_init|, with E_tot below T_K.)"""
    k_t, k_o = np.array([1.4, 8424.0, 391_412.0]), np.array([6.34, 5.24, 1302.7])
    p = apply_changes(SaipParameters(), {
        "e_max": 5.0, "stiffness_translational": tuple(k_t), "stiffness_rotational": tuple(k_o),
        "stiffness_coupling": (-2.5, 18.9, 20_322.7)})
    H_td = np.eye(4)  # the tool in the desired frame, where V_P_init < 0 for this K
    H_td[:3, :3] = pin.exp3(np.array([3.21, -0.87, -0.5]))
    H_td[:3, 3] = (-0.0039, -0.016, 0.0034)
    q = np.array([0.3, 0.5, -0.2, 1.2, 0.1, -0.6, 0.2])
    s = robot_model.compute(q, np.zeros(N))
    target = SaipTarget(s.H_t0 @ np.linalg.inv(H_td))
    direction = np.ones(N) / np.sqrt(0.5 * np.ones(N) @ s.M @ np.ones(N))  # T_K = 1 J
    for kinetic in (0.5 * p.e_max, 2.0 * p.e_max):
        out = SaipController(robot_model, p).step(q, np.sqrt(kinetic) * direction, target, DT)
        assert out.energy_kinetic == pytest.approx(kinetic)
        assert out.energy_potential_initial < -10.0  # the case is exercised
        assert out.energy_potential == 0.0
        assert out.energy_total == out.energy_kinetic
        assert out.stiffness_scale == (1.0 if kinetic <= p.e_max else 0.0)


# --- E_max while tracking (issue #13): the feedforward energy limiter μ --------------------

TRACK_STEPS = 400  # 0.4 s of closed loop per example


@dataclass(frozen=True)
class Tracking:
    """A closed-loop example: parameters, a sine reference on some joints (or none: a pose
    step), the start."""

    changes: dict[str, object]
    amplitude: np.ndarray
    frequency: float
    q_target: np.ndarray | None


@st.composite
def tracking_cases(draw: st.DrawFn, model: RobotModel) -> Tracking:
    """E_max from 10 mJ to 5 J, a reference whose own kinetic energy reaches several times
    that (up to the velocity limits), stiff or soft springs, feedforward on, P_max often too
    high to help; or, without a reference, a pose step of up to a few decimetres."""
    v_max = model.limits.velocity
    frequency = draw(st.floats(0.3, 2.0))
    amplitude = draw(signed()) * draw(st.sampled_from((0.1, 0.3, 0.6)))
    amplitude = np.clip(amplitude, -0.9 * v_max / (2 * np.pi * frequency),
                        0.9 * v_max / (2 * np.pi * frequency))
    with_reference = draw(st.booleans())
    changes: dict[str, object] = {
        "e_max": draw(st.floats(-2.0, np.log10(5.0)).map(lambda e: 10**e)),
        "p_max": draw(st.sampled_from((1.0, 20.0, 2000.0))),
        "stiffness_translational": (draw(st.sampled_from((200.0, 800.0, 5000.0))),) * 3,
        "stiffness_rotational": (draw(st.sampled_from((10.0, 30.0, 300.0))),) * 3,
        "joint_damping": tuple(draw(st.sampled_from((0.2, 1.0))) * np.array(
            (10.0, 10.0, 5.0, 5.0, 2.0, 2.0, 2.0))),
        "feedforward_enabled": True,
        "coriolis_compensation_enabled": draw(st.booleans()),
        "tank_energy_initial": (20.0,) * N, "tank_energy_max": (50.0,) * N,
        "feedforward_energy_horizon": draw(st.sampled_from((0.002, 0.01, 0.1))),
    }
    q_target = None if with_reference else REST + 0.4 * draw(signed())
    return Tracking(changes, amplitude if with_reference else np.zeros(N), frequency, q_target)


REST = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


def track(model: RobotModel, urdf_path: object, case: Tracking, limited: bool
          ) -> list[SaipOutput]:
    """The closed loop on a Pinocchio plant (gravity by the robot), the target sampled by a
    `TargetFollower` at each period's stamp as the node does."""
    from closed_loop import Plant  # noqa: PLC0415 - test support, beside this file

    p = apply_changes(SaipParameters(), {**case.changes,
                                         "feedforward_energy_limited": limited})
    ctrl, plant = SaipController(model, p), Plant(urdf_path, p.gravity_compensation, 4,
                                                  model.armature)
    follower = TargetFollower(model)
    follower.hold(SaipTarget(model.tool_pose(REST).copy()))
    if case.q_target is not None:
        follower.submit(SaipTarget(model.tool_pose(np.clip(
            case.q_target, model.limits.position_lower, model.limits.position_upper)).copy()), 0)
    else:
        w = 2.0 * np.pi * case.frequency
        times = np.arange(0.0, TRACK_STEPS * DT + 0.01, 0.01)
        follower.submit(JointTrajectoryPlan.build(
            0, times.tolist(), [REST + case.amplitude * np.sin(w * t) for t in times],
            [case.amplitude * w * np.cos(w * t) for t in times],
            [-case.amplitude * w * w * np.sin(w * t) for t in times], model.limits), 0)
    q, qd, outputs = REST.copy(), np.zeros(N), []
    for k in range(TRACK_STEPS):
        target = follower.target(k * 1_000_000, q, qd, p.setpoint_timeout)
        out = ctrl.step(q, qd, target, DT)
        q, qd = plant.step(q, qd, out.tau_applied, DT)
        outputs.append(out)
    return outputs


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_e_max_holds_while_tracking_in_every_cycle(
    robot_model: RobotModel, urdf_path: object, data: st.DataObject
) -> None:
    """From rest, with a moving reference and feedforward or a pose step: T_K < E_max and
    E_tot ≤ E_max in every cycle, to rounding (the one-period lag of the sampled state did
    not show: the limiter keeps T_K off E_max by a margin of about P̄Δt). The thesis' variant
    (μ = 1) runs beside it and is counted: it exceeds E_max in about a seventh of these
    cases, by up to 500 times."""
    case = data.draw(tracking_cases(robot_model))
    e_max = float(case.changes["e_max"])  # type: ignore[arg-type]
    outputs = track(robot_model, urdf_path, case, limited=True)
    for o in outputs:
        assert o.energy_kinetic < e_max
        assert o.energy_total <= e_max * (1.0 + ROUNDING), f"E_tot {o.energy_total} J"
        assert 0.0 <= o.feedforward_scale <= 1.0
    if min(o.feedforward_scale for o in outputs) < 1.0:
        event("μ < 1")
    thesis = max(o.energy_total for o in track(robot_model, urdf_path, case, limited=False))
    event("reference" if case.q_target is None else "pose step")
    if thesis > e_max * (1.0 + ROUNDING):
        event("the thesis' variant exceeds E_max")


def test_the_thesis_feedforward_exceeds_e_max_where_the_limited_one_does_not(
        robot_model: RobotModel, urdf_path: object) -> None:
    """A1 and A2 swinging at 1 Hz (the reference's own T_K about 1.5 J) under E_max 0.3 J:
    with the thesis' feedforward T_K passes E_max and λ = 0 cannot help; with μ it stays
    below, μ acting."""
    case = Tracking({"e_max": 0.3, "p_max": 2000.0, "feedforward_enabled": True,
                     "tank_energy_initial": (20.0,) * N, "tank_energy_max": (50.0,) * N},
                    np.array([0.25, 0.25, 0, 0, 0, 0, 0]), 1.0, None)
    thesis = track(robot_model, urdf_path, case, limited=False)
    assert max(o.energy_total for o in thesis) > 2.0 * 0.3
    limited = track(robot_model, urdf_path, case, limited=True)
    assert max(o.energy_total for o in limited) <= 0.3 * (1.0 + ROUNDING)
    assert min(o.feedforward_scale for o in limited) < 0.5
