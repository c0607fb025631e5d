"""Experiment fixture: a faulty upper layer, for the thesis' out-of-control runs (Figs 6.11–6.14).

Not part of the controller the thesis designs. It stands in for an upper layer (a planner, a
learned policy, a mistuned gain) that goes wrong: negative damping τ_fault,i = +d_i q̇_i,
positive velocity feedback that pumps energy into joint i at the rate d_i q̇_i² and makes it
run away exponentially. The step adds τ_fault after the safety layer (λ, β do not see it), to
the torque that goes into the energy tanks: only the passivity layer stands between the fault
and the arm, which is what chapter 4 claims is enough. With ``tanks_enabled`` false the same
fault shows the unprotected arm.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .screw import FloatArray


def negative_damping_torque(d_fault: FloatArray, qd: FloatArray) -> FloatArray:
    """τ_fault = +d ⊙ q̇, (n,) [N·m]: power dᵢq̇ᵢ² ≥ 0 into every faulty joint.

    Args:
        d_fault: fault gains d_i ≥ 0, (n,) [N·m·s/rad].
        qd: joint velocities, (n,) [rad/s].
    Example: d = (0, 0, 2), q̇ = (1, 1, −0.5) gives (0, 0, −1) [N·m], power 0.5 W.
    Raises:
        InputError: the shapes differ or a gain is negative.
    """
    if d_fault.shape != qd.shape:
        raise InputError("fault_negative_damping", d_fault, f"need shape {qd.shape}")
    if np.any(d_fault < 0.0):
        raise InputError("fault_negative_damping", d_fault, "gains must be ≥ 0")
    return d_fault * qd


def with_fault(tau: FloatArray, d_fault: FloatArray | None, qd: FloatArray) -> FloatArray:
    """τ + τ_fault when a fault is configured (``d_fault`` not None), else τ unchanged."""
    return tau if d_fault is None else tau + negative_damping_torque(d_fault, qd)
