"""Screw-theory conventions of chapter 2 and the one change of coordinates the cycle needs.

Twists are column 6-vectors ``T = [ω; v]`` (rotational part first, (2.6)); wrenches are
``W = [m; f]`` stored as 6-vectors (the thesis writes them as row vectors, (2.18)), so that
power is ``W · T`` (2.19). Pinocchio orders both [linear; angular]. The general operators
come from Pinocchio: the tilde operator (2.7) is ``pin.skew`` and its inverse ``pin.unSkew``
(of the antisymmetric part), (H_i^j)⁻¹ (2.2) is ``pin.SE3(H).inverse()``, the adjoint (2.10)
``pin.SE3(H).action`` (in Pinocchio's order). Only the wrench change of coordinates (3.9) is
written out here, on Python floats, for the 1 kHz step (see `wrench_to_base_rows`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
"""Python-float 3-vectors and row-major 3×3 matrices: for 3-dimensional algebra inside the
1 kHz cycle they cost a fraction of numpy's per-call overhead."""
Vec6 = tuple[float, float, float, float, float, float]
"""A twist or wrench as 6 Python floats, for the same reason."""


def mat3(A: FloatArray) -> Mat3:
    """A (3, 3) array as a `Mat3` of rows."""
    (a, b, c), (d, e, f), (g, h, i) = A.tolist()
    return ((a, b, c), (d, e, f), (g, h, i))


def wrench_to_base(W_t: FloatArray, H_t0: FloatArray) -> FloatArray:
    """Wrench change of coordinates from the tool frame to the base frame, (3.9) with (2.20).

    (W⁰)ᵀ = Ad_{H_0^t}ᵀ (Wᵗ)ᵀ, which for H_t^0 = (R, p) reads m⁰ = R mᵗ + p × (R fᵗ),
    f⁰ = R fᵗ: the moment about the base origin and the force, both in base coordinates.
    Power is invariant: W⁰ · T⁰ = Wᵗ · Tᵗ.

    Args:
        W_t: wrench [m; f] in the tool frame, (6,) [N·m, N].
        H_t0: tool pose in the base frame, (4, 4) [m].
    Returns:
        Wrench [m; f] in the base frame, (6,).
    """
    return np.array(wrench_to_base_rows(W_t.tolist(), H_t0.tolist()))


def wrench_to_base_rows(W_t: Sequence[float], H_t0_rows: Sequence[Sequence[float]]) -> Vec6:
    """`wrench_to_base` (3.9, 2.20) on Python floats: W_t as 6 floats, H_t^0 as its 4 rows
    (``H_t0.tolist()``); returns the 6 floats of W⁰. The 1 kHz step's form (no arrays): it is
    Pinocchio's ``pin.SE3(H_t0).act(pin.Force(f, m))`` (tested equal to rounding), about
    0.5 µs a call against 3.3 µs (``python -m tools.bench_forms``)."""
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz), _ = H_t0_rows
    mx, my, mz, fx, fy, fz = W_t
    # f⁰ = R fᵗ, m⁰ = R mᵗ + p × f⁰ (2.20)
    f0x = r00 * fx + r01 * fy + r02 * fz
    f0y = r10 * fx + r11 * fy + r12 * fz
    f0z = r20 * fx + r21 * fy + r22 * fz
    return (
        (r00 * mx + r01 * my + r02 * mz) + (py * f0z - pz * f0y),
        (r10 * mx + r11 * my + r12 * mz) + (pz * f0x - px * f0z),
        (r20 * mx + r21 * my + r22 * mz) + (px * f0y - py * f0x),
        f0x,
        f0y,
        f0z,
    )
