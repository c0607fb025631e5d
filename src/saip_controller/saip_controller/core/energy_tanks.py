"""Per-joint energy tanks that make the SAIP controller passive (chapter 4).

This is the project's own reconstruction of the multi-DOF extension (section 4.3), which is
cut from the available copy of the thesis; only the 1-DOF scheme (4.7)–(4.9) and the figure
captions (Figs 4.3, 4.4, 6.9, 6.10) survive. The reconstruction:

- One tank per joint i, a unit-stiffness spring with state s_i > 0 and energy H_i = ½ s_i².
- A modulated transformer with ratio u_i couples it to joint i (4.7): ṡ_i = u_i q̇_i and the
  applied torque is τ_i = −u_i s_i, so Ḣ_i = s_i ṡ_i = −τ_i q̇_i: every joule the joint
  receives leaves the tank, every joule it returns fills it.
- Law (4.9) per joint, in continuous time (the discrete form is below): u_i = −τ_c,i / s_i
  (τ_i = τ_c,i, the desired torque passes) while H_i > ε or τ_c,i q̇_i < 0 (energy flows
  back). Otherwise, by `TankMode`:
  HARD   u_i = 0, the joint is cut from the controller (Fig. 6.9);
  SMOOTH u_i = −(τ_c,i / γ²) s_i with γ² = 2ε, i.e. τ_i = τ_c,i H_i / ε: the torque fades
         out continuously as the tank empties (Figs 4.4, 6.10), and is continuous at H_i = ε.
- Each tank has a capacity H_max,i; power flowing back into a full tank is dissipated (and
  counted), so the tanks can never be charged without bound by the robot.

Passivity argument. Everything active goes through the tanks: spring, damping, Coriolis
compensation, feedforward and any upper-layer torque. Gravity compensation Ĝ(q) bypasses
them: Ĝ(q) = ∂V_g/∂q is the gradient of a potential, so its power Ĝᵀq̇ = dV_g/dt is an exact
differential and it only cancels the (conservative) physical gravity; the arm with gravity
compensation is lossless with storage T_K (plus a bounded potential for a model mismatch).
The port towards the tanks then satisfies Σ_i ∫ τ_i q̇_i dt = Σ_i (H_i(0) − H_i(t)) − D(t)
with D ≥ 0 what full tanks dissipated: the controller cannot deliver more energy to the arm
than the tanks held initially plus what flowed back, whatever the upper layers command.

Discrete time (1 kHz): exact zero-order-hold accounting. The torque is held constant over
each period (zero-order hold, as FRI does), so the work it does on joint i over the period
from sample k−1 to sample k is exactly τ_{k−1,i} (q_{k,i} − q_{k−1,i}), however the arm moved
in between. At step k each tank therefore first books
    H_i ← H_i − τ_{k−1,i} (q_{k,i} − q_{k−1,i}),   then dissipates H_i − H_max,i if positive,
with τ_{k−1} the torque it delivered at the previous step and q_{k−1} the position it saw.
The sampled power τ_i q̇_i Δt would miss the held torque's self-work, which is
≈ κΔt² τᵀM⁻¹τ ≥ 0 per period (below): on the LWR's light wrist (M₇₇ ≈ 1.2e-4 kg·m²) that
created energy in closed loop. With the exact booking, tanks + arm conserve energy by
construction: every joule the held torque puts into joint i is taken from tank i, every
joule it takes back fills tank i or is dissipated (up to what the plant dissipates itself).
The booking needs no Δt, so it stays exact for a late cycle bridged by holding the last
command. Assumption: the torque booked is the one this object last returned, i.e. the one
the robot held; `forget_command` (or `reset`) makes the next step book nothing, for the
first step after a start or after the tanks were bypassed.

Gating (4.9) in discrete time. The new torque τ_k can only be gated against a prediction of
the coming period's outflow. With the model M(q)q̈ = τ + τ_b (τ_b the other torques the
model knows: −C(q,q̇)q̇ with gravity compensated) and q̈ held over the period, the joints move by
    Δq = Δt q̇ + κ Δt² M⁻¹(τ + τ_b),   κ ∈ [½, 1]:
κ = ½ in continuous time, κ = 1 for one semi-implicit Euler step per period (the test plant,
lwr_sim's MuJoCo with one substep), (m+1)/(2m) for m substeps. With τ_i = σ_i τ_c,i and
σ_i ∈ [0, 1], the outflow W_i = τ_i Δq_i of tank i is bounded, whatever κ ∈ [½, 1] and
whatever the other joints' scales σ_j ∈ [0, 1], by
    W̄_i(σ_i) = A_i σ_i² + B_i σ_i,
    A_i = Δt² (M⁻¹)_ii τ_c,i² ≥ 0                 (self-work of the held torque),
    B_i = Δt τ_c,i q̇_i + Δt² max(x_i, ½ x_i) + Δt² Σ_{j≠i} max(0, τ_c,i (M⁻¹)_ij τ_c,j),
    x_i = τ_c,i (M⁻¹τ_b)_i,
each term an upper bound of its counterpart in W_i, so each joint is gated on its own, in
one pass. Law (4.9) with the thesis' P_c replaced by the period's bound W̄_i(1) gives σ_i: 1
if H_i > ε or W̄_i(1) < 0 (energy flows back: always allowed); else 0 (HARD) or H_i/ε
(SMOOTH, continuous at H_i = ε). Then σ_i is lowered, if needed, to the largest value with
W̄_i(σ_i) ≤ max(H_i, 0): W̄_i is a convex quadratic through 0, so that is its positive root.
Hence a tank at or below zero delivers no positive power.

Scaling the command afterwards. W̄_i is convex with W̄_i(0) = 0, so W̄_i(α σ_i) ≤ α W̄_i(σ_i)
≤ max(H_i, 0) for α ∈ [0, 1]: a command scaled toward zero after the gate (the step's power
clamp, `scale_command`) keeps every bound above, as long as the tanks book the scaled one.

Residual: if the plant follows the model over the period, W_i ≤ W̄_i ≤ H_i and no H_i goes
below zero (up to rounding). What the model does not know — contacts, model errors, the
change of M, C within the period (O(Δt³)), a period longer than Δt — can make the booked
work exceed the prediction, so H_i can dip below zero by one period's misprediction. The
booking stays exact (H_i is not clipped: the ledger is the real energy), and a tank at or
below zero delivers no positive power until energy flows back into it.

Gravity in discrete time. Under FRI the robot adds G(q) itself, continuously, and the
argument above holds as is. When the controller adds Ĝ(q_k), held over the period, its
work Ĝ(q_k)ᵀΔq differs from the potential's change by −½ Δqᵀ(∂G/∂q)Δq + O(Δq³): second
order, of either sign, not routed through the tanks (it is a property of the held
gravity compensation, not of the active torques).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from .errors import InputError, ParameterError
from .screw import FloatArray


class TankMode(StrEnum):
    """Behaviour of a tank whose energy is at or below ε while the controller draws power."""

    HARD = "hard"
    """u_i = 0: cut the joint from the controller (Fig. 6.9)."""
    SMOOTH = "smooth"
    """u_i = −(τ_c,i/γ²) s_i, γ² = 2ε: torque fades as τ_c,i H_i/ε (Figs 4.4, 6.10)."""


def tank_torque(tau_c: float, outflow: float, H: float, epsilon: float, mode: TankMode) -> float:
    """Torque τ_i = −u_i s_i that joint i's transformer passes under law (4.9) [N·m].

    Before the cap on the period's outflow (`EnergyTanks.exchange`). The law is linear in
    τ_c,i: with τ_c = 1 it returns the scale σ_i.

    Args:
        tau_c: desired (already saturated) torque τ_c,i [N·m].
        outflow: energy τ_c,i would draw from the tank over the coming period [J], the
            discrete counterpart of the thesis' P_c; negative when energy flows back.
        H: tank energy H_i [J]; may be below zero after a misprediction.
        epsilon: threshold ε > 0 [J].
        mode: behaviour at or below ε.
    """
    if H > epsilon or outflow < 0.0:  # noqa: SIM300 - H is the thesis' symbol
        return tau_c  # u_i = −τ_c,i / s_i
    if mode is TankMode.HARD or H <= 0.0:
        return 0.0  # u_i = 0
    return tau_c * (H / epsilon)  # u_i = −(τ_c,i / γ²) s_i, γ² = 2ε


def _largest_scale(A: float, B: float, H: float) -> float:
    """Largest σ ≥ 0 with A σ² + B σ ≤ H, for A ≥ 0, H ≥ 0, called when some σ ≤ 1 exceeds H.

    The positive root, in the form without cancellation for B > 0 (then also valid at A = 0).
    """
    root = math.sqrt(B * B + 4.0 * A * H)
    return 2.0 * H / (B + root) if B > 0.0 else (root - B) / (2.0 * A)


class TankLedger(NamedTuple):
    """The tanks' live state arrays, each (n,), for the compiled step (`compiled_step`), which
    books and gates them in place with `EnergyTanks.exchange`'s arithmetic. They are the same
    array objects for the tanks' whole life: every change is made in place.

    Attributes:
        H: energies H_i [J].
        D: energy dissipated by full tanks since the last reset [J].
        H_max: capacities H_max,i [J].
        tau_last: the torque last delivered, booked at the next step [N·m].
        q_last: the positions it was delivered at [rad]; NaN: nothing to book.
    """

    H: FloatArray
    D: FloatArray
    H_max: FloatArray
    tau_last: FloatArray
    q_last: FloatArray


class EnergyTanks:
    """The state of the n energy tanks and their 1 kHz accounting (see the module docstring).

    `energy` and `dissipated` are read-only views of the live state (they change with each
    `exchange`): copy them to keep a value.
    """

    def __init__(
        self, H_initial: FloatArray, H_max: FloatArray, epsilon: float, mode: TankMode
    ) -> None:
        """Create full-as-configured tanks; the first `exchange` books nothing.

        Args:
            H_initial: initial energies, (n,) [J], 0 ≤ H_initial ≤ H_max.
            H_max: capacities, (n,) [J].
            epsilon: depletion threshold ε > 0 [J].
            mode: behaviour at or below ε.
        Raises:
            ParameterError: the energies are not of one length, negative, or above H_max,
                or ε is not positive.
        """
        H_max_arr = np.array(H_max, dtype=float)
        self._H = np.zeros_like(H_max_arr)
        self._D = np.zeros_like(H_max_arr)
        self._H_max = H_max_arr
        self._H_max_list: list[float] = []
        self._epsilon = 0.0
        self._mode = mode
        self._tau_last = np.zeros_like(H_max_arr)
        self._q_last = np.full_like(H_max_arr, math.nan)  # NaN: nothing to book
        self.configure(H_max_arr, epsilon, mode)
        self.reset(H_initial)
        self._energy_view = self._H.view()
        self._energy_view.setflags(write=False)
        self._dissipated_view = self._D.view()
        self._dissipated_view.setflags(write=False)

    @property
    def energy(self) -> FloatArray:
        """Tank energies H_i, (n,) [J] (read-only live view)."""
        return self._energy_view

    @property
    def dissipated(self) -> FloatArray:
        """Energy dissipated by full tanks since the last reset, (n,) [J] (read-only view)."""
        return self._dissipated_view

    @property
    def ledger(self) -> TankLedger:
        """The live state arrays (`TankLedger`), which the compiled step books in place as
        this class' own methods do."""
        return TankLedger(H=self._H, D=self._D, H_max=self._H_max, tau_last=self._tau_last,
                          q_last=self._q_last)

    @property
    def depleted(self) -> FloatArray:
        """H_i ≤ ε: the tanks where law (4.9) cuts or fades the outgoing power, (n,) bool."""
        return self._H <= self._epsilon  # noqa: SIM300

    def snapshot(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Read-only copies of (`energy`, `depleted`, `dissipated`) to hand out: unlike the
        live views they keep their values whatever the tanks do next."""
        H, depleted, D = self._H.copy(), self.depleted, self._D.copy()
        for a in (H, depleted, D):
            a.setflags(write=False)
        return H, depleted, D

    def configure(self, H_max: FloatArray, epsilon: float, mode: TankMode) -> None:
        """Change capacity, threshold and mode between steps; energy above a new capacity
        is dissipated (and counted) at once. The command being held is still booked."""
        H_max_arr = np.asarray(H_max, dtype=float)
        if H_max_arr.shape != self._H.shape or not np.all(np.isfinite(H_max_arr)):
            raise ParameterError("tank_energy_max", H_max, f"need {self._H.size} finite values")
        if np.any(H_max_arr <= 0.0):
            raise ParameterError("tank_energy_max", H_max, "capacities must be > 0")
        if not (np.isfinite(epsilon) and epsilon > 0.0):
            raise ParameterError("tank_epsilon", epsilon, "must be finite and > 0")
        self._H_max[:] = H_max_arr
        self._H_max_list = H_max_arr.tolist()
        self._epsilon = float(epsilon)
        self._mode = TankMode(mode)
        excess = np.maximum(self._H - self._H_max, 0.0)
        self._D += excess
        self._H -= excess

    def reset(self, H_initial: FloatArray) -> None:
        """Refill the tanks to H_initial, zero the dissipation count, forget the last command
        (the next `exchange` books nothing)."""
        H0 = np.asarray(H_initial, dtype=float)
        if H0.shape != self._H.shape or not np.all(np.isfinite(H0)):
            raise ParameterError(
                "tank_energy_initial", H_initial, f"need {self._H.size} finite values"
            )
        if np.any(H0 < 0.0) or np.any(self._H_max < H0):
            raise ParameterError("tank_energy_initial", H_initial, "need 0 ≤ H_i ≤ H_max,i")
        self._H[:] = H0
        self._D[:] = 0.0
        self.forget_command()

    def forget_command(self) -> None:
        """The torque last returned is not being applied through the tanks (a start, or the
        tanks are bypassed): the next `exchange` books nothing."""
        self._q_last[:] = math.nan

    def scale_command(self, alpha: float) -> None:
        """The command the last `exchange` returned is sent scaled by α ∈ [0, 1] (the step's
        power clamp): book that one at the next step. The gate's bound still holds for it
        (module docstring, "Scaling the command afterwards").

        Raises:
            InputError: α is outside [0, 1]; a larger α could overdraw a tank.
        """
        if not 0.0 <= alpha <= 1.0:
            raise InputError("alpha", alpha, "need 0 ≤ α ≤ 1")
        self._tau_last *= alpha

    def exchange(
        self,
        tau_c: FloatArray,
        q: FloatArray,
        qd: FloatArray,
        dt: float,
        Minv: FloatArray,
        tau_bias: FloatArray,
    ) -> FloatArray:
        """One step: book the held torque's work, then gate the new torque by (4.9).

        Order (module docstring): H_i ← H_i − τ_{k−1,i}(q_{k,i} − q_{k−1,i}) → dissipate what
        exceeds H_max,i → law (4.9) on the bound W̄_i(1) of the coming period's outflow →
        lower σ_i until W̄_i(σ_i) ≤ max(H_i, 0). The returned torque is the one booked at
        the next step: it must be what the robot holds, so saturate τ_c before.

        Args:
            tau_c: desired torque after saturation, (n,) [N·m].
            q: measured joint positions, (n,) [rad].
            qd: measured joint velocities, (n,) [rad/s].
            dt: duration Δt > 0 of the coming period [s].
            Minv: M(q)⁻¹, (n, n) [1/(kg·m²)].
            tau_bias: τ_b, the other torques the model expects on the joints over the
                period besides the tanks' (−C(q,q̇)q̇ with gravity compensated), (n,) [N·m].
        Returns:
            The torque τ = σ ⊙ τ_c the tanks deliver (to be applied), (n,) [N·m], σ ∈ [0, 1].
        """
        q_now = q.tolist()
        H = self._book(q_now)
        # The bound W̄_i(σ_i) = A_i σ_i² + B_i σ_i of the coming period's outflow, with
        # Σ_j max(0, c_ij) = ½ Σ_j (c_ij + |c_ij|) for c_ij = τ_c,i (M⁻¹)_ij τ_c,j: three
        # mat-vec products instead of n² element operations; the rest per joint, on floats.
        Minv_tau = Minv.dot(tau_c).tolist()  # (M⁻¹ τ_c)_i
        Minv_abs_tau = np.abs(Minv).dot(np.abs(tau_c)).tolist()  # (|M⁻¹| |τ_c|)_i
        Minv_bias = Minv.dot(tau_bias).tolist()  # (M⁻¹ τ_b)_i
        dt2 = dt * dt
        epsilon, mode = self._epsilon, self._mode
        tau: list[float] = []
        for i, (tau_i, qd_i, H_i, Minv_ii) in enumerate(
            zip(tau_c.tolist(), qd.tolist(), H, Minv.diagonal().tolist(), strict=True)
        ):
            own = Minv_ii * tau_i * tau_i  # c_ii ≥ 0
            coupled = 0.5 * (tau_i * Minv_tau[i] + abs(tau_i) * Minv_abs_tau[i]) - own
            x_i = tau_i * Minv_bias[i]
            A_i = dt2 * own
            B_i = dt * tau_i * qd_i + dt2 * ((x_i if x_i >= 0.0 else 0.5 * x_i) + coupled)
            outflow = A_i + B_i  # W̄_i(1)
            if H_i > epsilon:  # (4.9): σ_i = 1, so W̄_i(σ_i) = W̄_i(1) and max(H_i, 0) = H_i
                tau.append(_largest_scale(A_i, B_i, H_i) * tau_i if outflow > H_i else tau_i)
                continue
            s = tank_torque(1.0, outflow, H_i, epsilon, mode)  # (4.9) on W̄_i(1): σ_i
            H_free = 0.0 if H_i < 0.0 else H_i  # max(H_i, 0)
            if s > 0.0 and A_i * s * s + B_i * s > H_free:  # would overdraw: cap at H_i
                s = _largest_scale(A_i, B_i, H_free)
            tau.append(s * tau_i)
        self._tau_last[:] = tau
        self._q_last[:] = q_now
        return np.array(tau)

    def _book(self, q_now: list[float]) -> list[float]:
        """The first half of `exchange`: H_i ← H_i − τ_{k−1,i}(q_{k,i} − q_{k−1,i}), the
        exact work of the torque held since the last step (none after a start), then what
        exceeds H_max,i dissipated and counted. Stores and returns the energies, as floats."""
        H = self._H.tolist()
        q_last = self._q_last.tolist()
        if not math.isnan(q_last[0]):
            H = [H_i - tau_i * (q_i - q_last_i)
                 for H_i, tau_i, q_i, q_last_i in zip(H, self._tau_last.tolist(), q_now, q_last,
                                                      strict=True)]
        D: list[float] | None = None  # the dissipation counts as floats, once one changes
        for i, H_max_i in enumerate(self._H_max_list):
            if H[i] > H_max_i:  # inflow into a full tank is dissipated
                if D is None:
                    D = self._D.tolist()
                D[i] += H[i] - H_max_i
                H[i] = H_max_i
        if D is not None:
            self._D[:] = D
        self._H[:] = H
        return H
