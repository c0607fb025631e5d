"""Energy and power limiter of the safety-aware controller (section 3.2.2, (3.19)–(3.29)).

The limiter shapes the impedance: λ scales every co-stiffness (3.23) so that the kinetic
energy plus the spring's potential stays below E_max (3.24) wherever the kinetic energy alone
does; β scales the joint damping (3.27) so that the power the layers above the tanks ask for
stays below P_max (3.28). The torque limits and the tanks change that torque afterwards, so
the step ends with a clamp α on the torque sent (`power_scale`), which is what bounds the
power that reaches the arm. Every corner case the print leaves open is closed here, see
each function.

Names: the thesis marks the quantities of the initial (unscaled) stiffness and damping with a
subscript i (G_xi, V_Pi, E_toti, B̄_i), which also means joint i. Here they are ``_init``
(G_init, V_P_init, E_tot_init, B̄_init), so that ``_i`` always means joint i.
"""

from __future__ import annotations

import math

from .screw import FloatArray


def kinetic_energy(M: FloatArray, qd: FloatArray) -> float:
    """T_K = ½ q̇ᵀ M(q) q̇ (3.19) [J]. M (n, n) [kg·m²], q̇ (n,) [rad/s]."""
    return 0.5 * float(qd.dot(M).dot(qd))


def total_energy(T_K: float, V_P: float) -> float:
    """E_tot = T_K + V_P (3.22 with the initial co-stiffness, 3.25 with the scaled one) [J]."""
    return T_K + V_P


def positive_potential(V_P_init: float) -> float:
    """V_P_init⁺ = max(V_P_init, 0) [J]: the spring's potential as the energy limiter counts it.

    With coupling stiffness (K_c ≠ 0) V_P_init < 0 far from the rest pose (`potential_energy`).
    Counted as it is, it would offset the kinetic energy in E_tot (3.22): the spring would
    stay on up to T_K = E_max + |V_P_init|. Counted as 0 it offsets nothing: E_tot ≥ T_K always.
    """
    return V_P_init if V_P_init > 0.0 else 0.0


def stiffness_scale(T_K: float, V_P_init: float, E_max: float) -> float:
    """Energy limiter λ (3.24): scale of every co-stiffness, G_x = λ G_x,init (3.23).

    With V_P_init⁺ = `positive_potential`(V_P_init): λ = 1 if E_tot_init = T_K + V_P_init⁺
    ≤ E_max, else (E_max − T_K)/V_P_init⁺ clipped to [0, 1].
    Corner cases:
    - T_K ≥ E_max (the arm alone already holds the allowed energy): λ = 0, spring off; the
      unclipped formula would be negative, i.e. a spring pushing away from the target.
    - V_P_init ≤ 0 (at H_t = H_d, or with coupling stiffness far from it, see
      `potential_energy`): V_P_init⁺ = 0, no division; λ = 1 while T_K ≤ E_max, else 0.
    Invariant: λ ∈ [0, 1]; T_K + λ V_P_init⁺ ≤ E_max whenever T_K ≤ E_max, λ = 0 whenever
    T_K > E_max. λ scales the spring alone: it cannot bound T_K.

    Args:
        T_K: kinetic energy (3.19) [J].
        V_P_init: spring potential with the initial co-stiffness (3.22) [J].
        E_max: energy threshold [J], > 0.
    """
    # `positive_potential`, written out: `compiled_step` compiles this very function
    V_plus = V_P_init if V_P_init > 0.0 else 0.0
    if T_K + V_plus <= E_max:
        return 1.0
    if T_K >= E_max:  # noqa: SIM300 - thesis symbols, not constants
        return 0.0
    return min(1.0, (E_max - T_K) / V_plus)  # V_plus > 0 here


def feedforward_scale(P_u: float, T_K: float, E_max: float, horizon: float) -> float:
    """Feedforward energy limiter μ ∈ [0, 1] (beyond the thesis, README): the scale of the
    terms λ does not scale that can add kinetic energy, τ_u = Ĉq̇ + τ_FF (3.18, 3.31).

    μ = 1 if P_u ≤ P̄, else P̄/P_u, with the budget P̄ = max(E_max − T_K, 0)/horizon: their
    power μP_u into the arm never exceeds the kinetic headroom spent over ``horizon``, so T_K
    approaches E_max at most exponentially and λ (3.24) keeps E_tot ≤ E_max. A negative
    P_u (they take energy out) is never scaled; P_u not finite gives μ = 0.

    Args:
        P_u: τ_uᵀq̇ [W].
        T_K: kinetic energy (3.19) [J].
        E_max: energy threshold [J], > 0.
        horizon: τ_E > 0 [s], the time constant of the approach to E_max.
    """
    budget = (E_max - T_K) / horizon if T_K < E_max else 0.0  # noqa: SIM300 - symbols
    if P_u <= budget:
        return 1.0
    return budget / P_u if P_u < math.inf else 0.0


def manipulator_power(tau_active: FloatArray, qd: FloatArray) -> float:
    """P_cm = τ_activeᵀ q̇ (3.26) [W]: power from the controller into the manipulator.

    The thesis counts the spring and the damping; this project counts every torque that
    goes through the energy tanks (spring, damping, Coriolis compensation, feedforward,
    upper-layer torque, an injected fault), so that P_max bounds the real active power.
    Gravity compensation is excluded, it is P_cg (`gravity_power`).
    """
    return float(tau_active.dot(qd))


def gravity_power(G: FloatArray, qd: FloatArray) -> float:
    """P_cg = Ĝ(q)ᵀ q̇ (3.26) [W]: power spent on gravity compensation, not limited."""
    return float(G.dot(qd))


def damping_scale(P_undamped: float, P_damping_init: float, P_max: float) -> float:
    """Power limiter β (3.28): scale of the joint damping, B̄ = β B̄_init (3.27).

    With P_cm(β) = P_undamped − β P_damping_init, β = 1 if P_cm(1) ≤ P_max, else
    β = (P_undamped − P_max)/P_damping_init so that P_cm(β) = P_max.
    Corner cases:
    - β ≥ 1 always: P_cm(1) > P_max means P_undamped − P_max > P_damping_init ≥ 0.
    - P_damping_init = q̇ᵀB̄_init q̇ = 0 (at rest, or moving only joints without damping):
      no division; P_cm cannot be changed by β, so β = 1 (at rest P_cm = 0 ≤ P_max).
    - P_damping_init so small that the quotient overflows (vanishing q̇ or B̄_init): β = 1 as
      above; an infinite β would make ∞·0 = NaN torques on the joints at rest.
    β alone does not bound what is sent: `power_scale` does.

    Args:
        P_undamped: power of all active torques except the damping, ((3.26) without −B̄q̇) [W].
        P_damping_init: q̇ᵀ B̄_init q̇ ≥ 0, power absorbed by the initial damping [W].
        P_max: power threshold [W], > 0.
    """
    if P_undamped - P_damping_init <= P_max or P_damping_init <= 0.0:
        return 1.0
    beta = (P_undamped - P_max) / P_damping_init
    return max(1.0, beta) if beta < math.inf else 1.0


def power_scale(P_cm: float, P_max: float) -> float:
    """Power clamp α on the active torque sent: α τ has the power α P_cm ≤ P_max.

    α = 1 if P_cm ≤ P_max (the torque passes unchanged), else P_max / P_cm ∈ (0, 1), and 0
    for a power that is not finite (a q̇ beyond any physical range overflows τᵀq̇). Needed
    after β (3.28) because the torque limits and the tanks change the torque β was computed
    on: clipping a braking joint, or a tank cutting one, raises the power. Scaling by
    α ∈ (0, 1] keeps the command inside the limits (per joint, Ĝ_i and Ĝ_i + τ_i lie in
    [−L_i, L_i], so does Ĝ_i + α τ_i between them) and never raises a tank's bound on its
    outflow (`EnergyTanks.scale_command`).

    Args:
        P_cm: power of the active torque after the limits and the tanks [W].
        P_max: power threshold [W], > 0.
    """
    if P_cm <= P_max:
        return 1.0
    return P_max / P_cm if P_cm < math.inf else 0.0
