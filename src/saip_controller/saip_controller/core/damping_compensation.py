"""Joint-space damping injection and model compensation terms of the control law (3.18).

τ = Jᵀ(q)(W_k⁰)ᵀ − B̄ q̇ + Ĉ(q,q̇)q̇ + Ĝ(q)   (3.18)

This module holds the last three terms. Who compensates gravity is a choice: under FRI the
KUKA controller cabinet already adds G(q) to the commanded torque (joint-impedance mode with
zero stiffness), so the controller must then not add it again.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from .screw import FloatArray


class GravityCompensation(StrEnum):
    """Who adds Ĝ(q) (3.18) to the torque sent to the joints."""

    CONTROLLER = "controller"
    """The controller adds Ĝ(q) to its command (plain torque-controlled robot)."""
    ROBOT = "robot"
    """The robot adds it itself (KUKA KRC under FRI); the command excludes Ĝ(q)."""


def damping_torque(b: FloatArray, qd: FloatArray, beta: float = 1.0) -> FloatArray:
    """Joint damping −β B̄_i q̇ with B̄_i = diag(b_i) (3.18, 3.27). (n,) [N·m].

    Args:
        b: damping coefficients b_i ≥ 0, (n,) [N·m·s/rad].
        qd: joint velocities, (n,) [rad/s].
        beta: damping scale β ≥ 1 from the power limiter (3.28).
    """
    return (-beta) * (b * qd)


def coriolis_compensation_torque(Cqd: FloatArray, enabled: bool) -> FloatArray:
    """Ĉ(q,q̇)q̇ (3.18) when enabled, else zeros. (n,) [N·m].

    Compensating it is not power-neutral: q̇ᵀC(q,q̇)q̇ = ½ q̇ᵀṀq̇ ≠ 0, so it is routed through
    the energy tanks like every other active term.
    """
    return np.array(Cqd) if enabled else np.zeros_like(Cqd)


def gravity_compensation_torque(G: FloatArray, mode: GravityCompensation) -> FloatArray:
    """Ĝ(q) (3.18) as the controller must send it: G for CONTROLLER, zeros for ROBOT. (n,)."""
    return np.array(G) if mode is GravityCompensation.CONTROLLER else np.zeros_like(G)
