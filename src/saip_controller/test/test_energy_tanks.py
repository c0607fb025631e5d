"""Energy tanks (4.7)–(4.9), multi-DOF reconstruction, in discrete time: the zero-order-hold
ledger is exact, the gate keeps every tank non-negative when the plant follows the model,
the laws are those of (4.9), and a faulty upper layer is bounded by what the tanks held."""

from __future__ import annotations

import numpy as np
import pytest

from saip_controller.core import EnergyTanks, InputError, ParameterError, TankMode, tank_torque

DT = 1e-3
N = 7


def make_tanks(mode: TankMode, H0: float = 1.0, H_max: float = 2.0) -> EnergyTanks:
    return EnergyTanks(np.full(N, H0), np.full(N, H_max), 0.05, mode)


def coupled_inverse_inertia(rng: np.random.Generator) -> np.ndarray:
    """A dense SPD M⁻¹ spanning four decades, like the LWR's (wrist (M⁻¹)_77 ~ 1e4)."""
    Q, _ = np.linalg.qr(rng.normal(size=(N, N)))
    return Q @ np.diag(np.logspace(0.0, 4.0, N)) @ Q.T


class HeldTorquePlant:
    """q̈ = M⁻¹(τ + τ_b + d) held over each period; Δq = Δt q̇ + κ Δt² q̈ (κ = 1: one
    semi-implicit Euler step, ½: exact for the held acceleration); d is unknown to the tanks."""

    def __init__(self, Minv: np.ndarray, kappa: float, rng: np.random.Generator) -> None:
        self.Minv, self.kappa = Minv, kappa
        self.q, self.qd = rng.normal(size=N), rng.normal(size=N)

    def step(self, tau: np.ndarray, tau_bias: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Apply τ for one period; returns the work τ ⊙ Δq it did."""
        qdd = self.Minv @ (tau + tau_bias + d)
        dq = DT * self.qd + self.kappa * DT * DT * qdd
        self.q, self.qd = self.q + dq, self.qd + DT * qdd
        return tau * dq


def random_run(
    tanks: EnergyTanks,
    rng: np.random.Generator,
    steps: int,
    kappa: float = 1.0,
    torque_scale: float = 100.0,
    disturbance: float = 0.0,
    scaled: bool = False,
) -> dict[str, np.ndarray]:
    """Random desired torques (noise plus a braking damper that refills the tanks) and known
    bias torques on a coupled plant, plus an unknown disturbance (random q̇ kicks between
    periods keep every regime visited). Returns, per joint: the real
    work Σ τΔq, the sampled Σ τq̇Δt, the scheme's stated difference Σ κΔt² τ q̈, max |τ/τ_c|,
    the min energy, and the worst step dip H_k − (min(H_{k−1}, 0) − m⁺_{k−1}) with m the
    disturbance's work on τ over the period (the misprediction). ``scaled``: every other
    command is sent scaled by a random α ∈ [0, 1] (`scale_command`, the step's power clamp)."""
    Minv = coupled_inverse_inertia(rng)
    plant = HeldTorquePlant(Minv, kappa, rng)
    zero = np.zeros(N)
    acc = {k: zero.copy() for k in ("work", "sampled", "stated", "ratio")}
    acc["H_min"], acc["dip"] = tanks.energy.copy(), np.full(N, -np.inf)
    mispredicted = zero
    for k in range(steps):
        plant.qd = 0.9 * plant.qd + 0.3 * rng.normal(size=N) * np.sqrt(np.diag(Minv))
        braking = (k // 250) % 2  # alternate draining and refilling phases
        brake = braking * rng.uniform(0.0, 0.8) / (DT * np.diag(Minv))  # resolved damper
        tau_c = torque_scale * rng.normal(size=N) / np.sqrt(np.diag(Minv)) - brake * plant.qd
        tau_bias = rng.normal(size=N)
        H_before = tanks.energy.copy()
        tau = tanks.exchange(tau_c, plant.q, plant.qd, DT, Minv, tau_bias)
        if scaled and k % 2:
            alpha = rng.uniform(0.0, 1.0)
            tanks.scale_command(alpha)
            tau = alpha * tau
        floor = np.minimum(H_before, 0.0) - np.maximum(mispredicted, 0.0)
        acc["dip"] = np.maximum(acc["dip"], floor - tanks.energy)
        acc["H_min"] = np.minimum(acc["H_min"], tanks.energy)
        d = disturbance * rng.normal(size=N) / np.sqrt(np.diag(Minv))
        acc["sampled"] += tau * plant.qd * DT
        acc["stated"] += kappa * DT * DT * tau * (Minv @ (tau + tau_bias + d))
        mispredicted = kappa * DT * DT * tau * (Minv @ d)
        acc["work"] += plant.step(tau, tau_bias, d)
        acc["ratio"] = np.maximum(acc["ratio"], np.abs(tau) / np.abs(tau_c))
    tanks.exchange(zero, plant.q, plant.qd, DT, Minv, zero)  # book the last period
    acc["H_min"] = np.minimum(acc["H_min"], tanks.energy)
    return acc


@pytest.mark.parametrize("kappa", [1.0, 0.75, 0.5])
@pytest.mark.parametrize("mode", list(TankMode))
def test_balance_is_exact_and_energy_never_negative(
    mode: TankMode, kappa: float, rng: np.random.Generator
) -> None:
    """ΔH_i = −Σ τ_i Δq_i − D_i exactly (D_i dissipated by the full tank), which is the
    sampled −Σ τ_i q̇_i Δt up to the scheme's stated term −Σ κΔt² τ_i q̈_i; and H_i ≥ 0 for
    any integration κ ∈ [½, 1] of the held period, with torques that drain and fill tanks."""
    tanks = make_tanks(mode)
    H0 = tanks.energy.copy()
    r = random_run(tanks, rng, 3000, kappa)
    np.testing.assert_allclose(tanks.energy - H0, -r["work"] - tanks.dissipated, atol=1e-12)
    np.testing.assert_allclose(r["work"], r["sampled"] + r["stated"], atol=1e-12)
    assert r["H_min"].min() >= -1e-15
    assert np.all(r["ratio"] <= 1.0)  # tanks only ever reduce a torque
    assert np.all(tanks.energy <= 2.0)
    assert tanks.dissipated.max() > 0.0  # some tank was full: the case is exercised
    assert r["H_min"].min() <= 0.05  # and some was depleted at times
    assert np.abs(r["stated"]).max() > 0.1  # the held torque's self-work matters here


@pytest.mark.parametrize("mode", list(TankMode))
def test_a_command_scaled_toward_zero_is_booked_and_keeps_every_tank_non_negative(
    mode: TankMode, rng: np.random.Generator
) -> None:
    """The power clamp sends α τ, α ∈ [0, 1]: the tanks book exactly that, and the gate's
    bound still holds for it (W̄_i convex through 0), so no tank goes below zero."""
    tanks = make_tanks(mode)
    H0 = tanks.energy.copy()
    r = random_run(tanks, rng, 3000, scaled=True)
    np.testing.assert_allclose(tanks.energy - H0, -r["work"] - tanks.dissipated, atol=1e-12)
    assert r["H_min"].min() >= -1e-15
    assert r["H_min"].min() <= 0.05  # some tank was depleted at times
    for alpha in (-0.1, 1.1, float("nan")):
        with pytest.raises(InputError, match="alpha"):
            tanks.scale_command(alpha)


@pytest.mark.parametrize("mode", list(TankMode))
def test_unknown_forces_dip_a_tank_by_at_most_the_misprediction(
    mode: TankMode, rng: np.random.Generator
) -> None:
    """Forces the model does not know (contacts, model errors): H_i may go below zero, but a
    period takes it below min(H_i, 0) only by the work the unknown force made τ_i do."""
    tanks = make_tanks(mode)
    H0 = tanks.energy.copy()
    r = random_run(tanks, rng, 3000, disturbance=30.0)
    assert r["H_min"].min() < 0.0  # the case is exercised
    assert r["dip"].max() <= 1e-15
    np.testing.assert_allclose(tanks.energy - H0, -r["work"] - tanks.dissipated, atol=1e-12)


@pytest.mark.parametrize("mode", list(TankMode))
def test_depleted_tank_delivers_no_positive_power(mode: TankMode) -> None:
    """H_i = 0: a torque that would draw energy is cut; one whose energy flows back passes,
    and the next step books its (negative) work into the tank."""
    tanks = EnergyTanks(np.zeros(N), np.full(N, 1.0), 0.05, mode)
    Minv, q, qd = np.eye(N), np.zeros(N), np.linspace(0.1, 1.0, N)
    tau = tanks.exchange(np.full(N, 10.0), q, qd, DT, Minv, np.zeros(N))
    np.testing.assert_array_equal(tau, np.zeros(N))
    tau = tanks.exchange(np.full(N, -10.0), q, qd, DT, Minv, np.zeros(N))
    np.testing.assert_array_equal(tau, np.full(N, -10.0))
    dq = DT * qd + DT * DT * (Minv @ tau)
    tanks.exchange(np.zeros(N), q + dq, qd, DT, Minv, np.zeros(N))
    np.testing.assert_allclose(tanks.energy, -tau * dq, rtol=1e-15)
    assert tanks.energy.min() > 0.0


def test_a_braking_torque_that_overshoots_is_not_backflow() -> None:
    """Damping −b q̇ on a light joint with b Δt (M⁻¹)_ii > 1: the sampled power is negative,
    but the held torque reverses the joint and does positive work; an empty tank cuts it."""
    tanks = EnergyTanks(np.zeros(1), np.ones(1), 0.05, TankMode.SMOOTH)
    Minv, qd = np.array([[1.0 / 1.2e-4]]), np.ones(1)
    tau_c = -0.6 * qd  # b Δt / M = 5
    assert tau_c @ qd < 0.0
    np.testing.assert_array_equal(
        tanks.exchange(tau_c, np.zeros(1), qd, DT, Minv, np.zeros(1)), np.zeros(1)
    )


def test_hard_mode_cuts_below_epsilon() -> None:
    assert tank_torque(5.0, 1.0, 0.049, 0.05, TankMode.HARD) == 0.0
    assert tank_torque(5.0, 1.0, 0.051, 0.05, TankMode.HARD) == 5.0
    assert tank_torque(-5.0, -1.0, 0.0, 0.05, TankMode.HARD) == -5.0
    assert tank_torque(5.0, 1.0, -0.01, 0.05, TankMode.SMOOTH) == 0.0  # no reversal below 0


def test_smooth_law_is_continuous_at_epsilon_and_fades_linearly() -> None:
    """τ_i = τ_c,i H_i / ε below ε (u_i = −(τ_c,i/γ²) s_i, γ² = 2ε): continuous at H_i = ε,
    for the law and for the whole gated step."""
    eps, tau_c = 0.05, 3.0
    below = tank_torque(tau_c, 1.0, eps * (1 - 1e-12), eps, TankMode.SMOOTH)
    above = tank_torque(tau_c, 1.0, eps * (1 + 1e-12), eps, TankMode.SMOOTH)
    assert below == pytest.approx(above, rel=1e-11)
    assert tank_torque(tau_c, 1.0, eps, eps, TankMode.SMOOTH) == pytest.approx(tau_c)
    for H in np.linspace(0.0, eps, 11):
        s = np.sqrt(2.0 * H)
        u = -(tau_c / (2.0 * eps)) * s  # the thesis' transmission ratio, γ² = 2ε
        assert tank_torque(tau_c, 1.0, H, eps, TankMode.SMOOTH) == pytest.approx(-u * s)
    steps = []
    for H in (eps * (1 - 1e-12), eps * (1 + 1e-12)):
        tanks = EnergyTanks(np.full(N, H), np.ones(N), eps, TankMode.SMOOTH)
        steps.append(tanks.exchange(np.full(N, tau_c), np.zeros(N), np.ones(N), DT,
                                    np.eye(N), np.zeros(N)))
    np.testing.assert_allclose(steps[0], steps[1], rtol=1e-11)


def test_overdraw_delivers_exactly_what_is_left() -> None:
    """Asked 0.2 J per joint with 0.1 J left: the scale solves W̄_i(σ_i) = H_i (uncoupled
    joints, no bias: the bound is the work of a semi-implicit Euler period), and the next
    booking empties the tanks."""
    tanks = EnergyTanks(np.full(N, 0.1), np.full(N, 1.0), 0.01, TankMode.HARD)
    Minv, q, qd = 2.0 * np.eye(N), np.zeros(N), np.full(N, 2.0)
    tau = tanks.exchange(np.full(N, 100.0), q, qd, DT, Minv, np.zeros(N))
    assert np.all(tau < 100.0)
    dq = DT * qd + DT * DT * (Minv @ tau)
    np.testing.assert_allclose(tau * dq, np.full(N, 0.1), rtol=1e-14)
    tanks.exchange(np.zeros(N), q + dq, qd, DT, Minv, np.zeros(N))
    np.testing.assert_allclose(tanks.energy, np.zeros(N), atol=1e-16)


def test_first_exchange_after_start_or_reset_books_nothing() -> None:
    tanks = make_tanks(TankMode.SMOOTH)
    args = (np.ones(N), np.zeros(N), DT, np.eye(N), np.zeros(N))
    tanks.exchange(np.ones(N), 5.0 * np.ones(N), *args[1:])  # start: nothing held before
    np.testing.assert_array_equal(tanks.energy, np.ones(N))
    tanks.exchange(np.ones(N), *args)  # q moved by −4 under τ = 1: 4 J flow back per joint
    np.testing.assert_allclose(tanks.energy, np.full(N, 2.0))  # ... into a full tank
    np.testing.assert_allclose(tanks.dissipated, np.full(N, 3.0))
    tanks.reset(np.full(N, 0.5))
    tanks.exchange(np.ones(N), 9.0 * np.ones(N), *args[1:])
    np.testing.assert_array_equal(tanks.energy, np.full(N, 0.5))
    tanks.forget_command()
    tanks.exchange(np.ones(N), *args)
    np.testing.assert_array_equal(tanks.energy, np.full(N, 0.5))


@pytest.mark.parametrize("mode", list(TankMode))
def test_faulty_upper_layer_is_bounded_by_the_tanks(
    mode: TankMode, rng: np.random.Generator
) -> None:
    """Negative damping and a ×1000 stiffness on a coupled joint chain with a wrist-light
    inertia: the energy put into the robot never exceeds the tanks' initial energy plus what
    flowed back, and its kinetic energy (semi-implicit Euler: below the work done) stays
    below what the tanks held."""
    tanks = make_tanks(mode, H0=0.5, H_max=1.0)
    H_initial = float(tanks.energy.sum())
    Minv = coupled_inverse_inertia(rng)
    M = np.linalg.inv(Minv)
    plant = HeldTorquePlant(Minv, 1.0, rng)
    plant.qd *= 0.01
    delivered = returned = 0.0
    zero = np.zeros(N)
    for _ in range(5000):
        tau_c = 5.0 * plant.qd - 1000.0 * 30.0 * plant.q  # negative damping, stiffness ×1000
        tau = tanks.exchange(tau_c, plant.q, plant.qd, DT, Minv, zero)
        flow = plant.step(tau, zero, zero)
        delivered += flow[flow > 0].sum()
        returned -= flow[flow < 0].sum()
        assert delivered - returned <= H_initial + 1e-12
        assert 0.5 * plant.qd @ M @ plant.qd <= H_initial + 1e-12
    assert tanks.energy.min() >= -1e-15
    assert delivered > 0.05 * H_initial  # it drew on the tanks (the coupled bound is cautious)
    unguarded = HeldTorquePlant(Minv, 1.0, np.random.default_rng(0))
    for _ in range(20):
        unguarded.step(5.0 * unguarded.qd - 1000.0 * 30.0 * unguarded.q, zero, zero)
    assert 0.5 * unguarded.qd @ M @ unguarded.qd > 1e3 * H_initial  # without tanks: runaway


def test_configure_dissipates_above_a_lowered_capacity_and_reset_refills() -> None:
    tanks = make_tanks(TankMode.SMOOTH, H0=1.5, H_max=2.0)
    tanks.configure(np.full(N, 1.0), 0.05, TankMode.HARD)
    np.testing.assert_array_equal(tanks.energy, np.full(N, 1.0))
    np.testing.assert_allclose(tanks.dissipated, np.full(N, 0.5))
    tanks.reset(np.full(N, 0.7))
    np.testing.assert_array_equal(tanks.energy, np.full(N, 0.7))
    np.testing.assert_array_equal(tanks.dissipated, np.zeros(N))
    with pytest.raises(ValueError, match="read-only"):
        tanks.energy[0] = 5.0


def test_invalid_tank_settings_raise_parameter_errors() -> None:
    with pytest.raises(ParameterError, match="tank_energy_initial"):
        EnergyTanks(np.full(N, 3.0), np.full(N, 2.0), 0.05, TankMode.HARD)
    with pytest.raises(ParameterError, match="tank_epsilon"):
        EnergyTanks(np.full(N, 1.0), np.full(N, 2.0), 0.0, TankMode.HARD)
    with pytest.raises(ParameterError, match="tank_energy_initial"):
        EnergyTanks(np.full(N, 1.0), np.full(N - 1, 2.0), 0.05, TankMode.HARD)
    with pytest.raises(ParameterError, match="tank_energy_max"):
        EnergyTanks(np.zeros(N), np.zeros(N), 0.05, TankMode.HARD)
