"""The spatial geometric spring of section 3.1.2 (Fasse/Stramigioli), in the thesis' symbols.

Frames: Ψ_0 base, Ψ_t tool, Ψ_d desired (the spring's rest frame). The printed (3.7) is
garbled; it is resolved here as H_t^d = (H_d^0)⁻¹ H_t^0, the pose of the tool in the desired
frame, with R = R_t^d and p = p_t^d (tool origin, desired coordinates). With that choice the
wrench (3.6) is exactly minus the derivative of the potential (3.21) along the tool's body
twist, which the tests check.

Wrenches are [m; f] 6-vectors acting on the tool. Stiffnesses are in [N/m] (K_t), [N·m/rad]
(K_o) and [N/rad] (K_c); positions in [m]; energies in [J].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import ParameterError
from .screw import FloatArray, Mat3, Vec3, Vec6, mat3


def co_stiffness(K_x: FloatArray) -> FloatArray:
    """Co-stiffness G_x = ½ tr(K_x) I − K_x (3.5); K_x = tr(G_x) I − G_x inverts it. (3,3)."""
    return 0.5 * float(np.trace(K_x)) * np.eye(3) - K_x


@dataclass(frozen=True, slots=True)
class CoStiffness:
    """The co-stiffness matrices (G_t, G_o, G_c) of one spring (3.5), each (3, 3), read-only.

    The wrench (3.6) and the potential (3.21) are linear in them, which is what lets the
    energy limiter scale the spring by one factor λ (3.23). K_t = tr(G_t) I − G_t is kept
    too (the translational terms are cheapest in it), and Python-float copies for the cycle.
    """

    G_t: FloatArray
    G_o: FloatArray
    G_c: FloatArray
    K_t: FloatArray
    has_coupling: bool
    _k_t: Mat3 = field(init=False, repr=False, compare=False)
    _g_o: Mat3 = field(init=False, repr=False, compare=False)
    _tr_g_o: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Cache Python-float copies of K_t and G_o."""
        object.__setattr__(self, "_k_t", mat3(self.K_t))
        object.__setattr__(self, "_g_o", mat3(self.G_o))
        object.__setattr__(self, "_tr_g_o", float(np.trace(self.G_o)))

    @classmethod
    def from_stiffness(cls, K_t: FloatArray, K_o: FloatArray, K_c: FloatArray) -> CoStiffness:
        """Build from the translational, rotational and coupling blocks of K (3.4), (3, 3).

        Raises:
            ParameterError: a block is not a symmetric (3, 3) matrix. The geometric spring
                (3.6) needs symmetric K_c: with a non-symmetric one, V_c has a linear term at
                H_t = H_d and (3.6) is no longer its gradient.
        """
        K = [np.array(K_x, dtype=float) for K_x in (K_t, K_o, K_c)]
        for name, K_x in zip(("K_t", "K_o", "K_c"), K, strict=True):
            if K_x.shape != (3, 3) or not np.array_equal(K_x, K_x.T):
                raise ParameterError(name, K_x.tolist(), "must be a symmetric (3, 3) matrix")
        G = [co_stiffness(K_x) for K_x in K]
        for A in (*G, K[0]):
            A.setflags(write=False)
        return cls(G_t=G[0], G_o=G[1], G_c=G[2], K_t=K[0], has_coupling=bool(np.any(K[2] != 0.0)))


class SpringEnergy(NamedTuple):
    """Potential energy components of the spring (3.20) [J]."""

    V_t: float
    V_o: float
    V_c: float

    @property
    def V_P(self) -> float:  # noqa: N802 - the thesis' symbol
        """V_P = V_t + V_o + V_c (3.20) [J]."""
        return self.V_t + self.V_o + self.V_c


def relative_configuration(H_t0: FloatArray, H_d0: FloatArray) -> FloatArray:
    """H_t^d = (H_d^0)⁻¹ H_t^0 (3.7, resolved): pose of the tool in the desired frame. (4, 4)."""
    return pin.SE3(H_d0).actInv(pin.SE3(H_t0)).homogeneous


def potential_energy(H_td: FloatArray, G: CoStiffness) -> SpringEnergy:
    """Potential energy of the spring (3.21) at the relative configuration H_t^d.

    V_t = −¼ tr(p̃ G_t p̃) − ¼ tr(p̃ R G_t Rᵀ p̃) = ¼ pᵀK_t p + ¼ p'ᵀK_t p'   (p' = Rᵀp)
    V_o = tr(G_o) − tr(G_o R)                                            (= (1 − cos θ) ωᵀK_oω)
    V_c = tr(G_c Rᵀ p̃)                        = −2 vex(Rᵀ G_c) · p'

    using tr(p̃ G p̃) = −pᵀK p and tr(A ω̃) = −2 vex(A) · ω. The constant tr(G_o) is not in the
    print: it makes V_o(I) = 0, so V_P ≥ 0 with equality only at H_t = H_d when K_t, K_o are
    positive definite and K_c = 0. With coupling (K_c ≠ 0) V_P is positive definite only
    near the rest pose: far from it V_c, linear in p, can win; the safety layer treats
    V_P_init ≤ 0 explicitly.

    Args:
        H_td: relative configuration (3.7), (4, 4).
        G: co-stiffness matrices (3.5).
    Returns:
        The three components [J].
    """
    V_t, V_o, V_c, _ = spring_terms(H_td, G)
    return SpringEnergy(V_t=V_t, V_o=V_o, V_c=V_c)


def elastic_wrench(H_td: FloatArray, G: CoStiffness) -> FloatArray:
    """Wrench W_k^t of the spring on the tool, in tool coordinates (3.6).

    m̃ = −2 as(G_o R) − as(G_t Rᵀ p̃ p̃ R) − 2 as(G_c p̃ R)
    f̃ = −Rᵀ as(G_t p̃) R − as(G_t Rᵀ p̃ R) − 2 as(G_c R)

    with R = R_t^d, p = p_t^d. Evaluated in the equivalent vector form (p' = Rᵀp, i.e. minus
    the desired origin in tool coordinates; vex(as(G_t p̃)) = ½ K_t p and
    as(G_t p̃' p̃') = −½ (p' × K_t p')˜):

    m = −2 vex(G_o R) + ½ p' × K_t p' − 2 vex(G_c p̃ R)
    f = −½ (Rᵀ K_t p + K_t p') − 2 vex(G_c R)

    It is dual to the tool's body twist: W · T_t^{t,0} = −dV_P/dt. For a small displacement
    it is K δχ (3.4), δχ the twist from the tool to the desired pose.

    Args:
        H_td: relative configuration (3.7), (4, 4).
        G: co-stiffness matrices (3.5).
    Returns:
        [m; f], (6,) [N·m, N].
    """
    return np.array(spring_terms(H_td, G)[3])


def spring_terms(
    H_td: FloatArray, G: CoStiffness, H_td_rows: list[list[float]] | None = None
) -> tuple[float, float, float, Vec6]:
    """The potential (3.21) and the wrench (3.6) of the spring in one pass, on Python floats.

    `potential_energy` and `elastic_wrench` (see them for the formulas) are this function;
    the 1 kHz step calls it once for both. The uncoupled terms are the vector forms written
    out on Python floats: about 1.5 µs a call against about 40 µs for the printed matrix
    forms in numpy, which would double the step (``python -m tools.bench_forms``);
    test_spatial_spring checks them against the printed (3.6) and (3.21). The coupling
    terms (K_c ≠ 0, off by default) stay in numpy.

    Args:
        H_td: relative configuration (3.7), (4, 4).
        G: co-stiffness matrices (3.5).
        H_td_rows: ``H_td.tolist()`` if the caller has it already.
    Returns:
        (V_t, V_o, V_c) [J] and the wrench [m; f] on the tool, tool coordinates [N·m, N].
    """
    rows = H_td.tolist() if H_td_rows is None else H_td_rows
    V_t, V_o, W, p_tool = uncoupled_terms(rows, G._k_t, G._g_o, G._tr_g_o)
    V_c = 0.0
    if G.has_coupling:  # V_c = −2 vex(Rᵀ G_c) · p'; m −= 2 vex(G_c p̃ R), f −= 2 vex(G_c R)
        R_np = H_td[:3, :3]
        V_c = -2.0 * float(pin.unSkew(R_np.T @ G.G_c) @ np.array(p_tool))
        cm = (2.0 * pin.unSkew(G.G_c @ pin.skew(H_td[:3, 3]) @ R_np)).tolist()
        cf = (2.0 * pin.unSkew(G.G_c @ R_np)).tolist()
        W = (W[0] - cm[0], W[1] - cm[1], W[2] - cm[2], W[3] - cf[0], W[4] - cf[1], W[5] - cf[2])
    return V_t, V_o, V_c, W


def uncoupled_terms(
    H_td_rows: Sequence[Sequence[float]], k_t: Mat3, g_o: Mat3, tr_g_o: float
) -> tuple[float, float, Vec6, Vec3]:
    """V_t, V_o (3.21) and the wrench (3.6) of a spring without coupling stiffness, on floats:
    the vector forms of `spring_terms`, from the rows of H_t^d, K_t, G_o and tr(G_o); and
    p' = Rᵀp, which the coupling terms need too.

    Python floats and tuples only, so that `compiled_step` compiles this very function.
    """
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz), _ = H_td_rows
    (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = k_t
    (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = g_o
    # p' = Rᵀp, K_t p, K_t p'
    ux = r00 * px + r10 * py + r20 * pz
    uy = r01 * px + r11 * py + r21 * pz
    uz = r02 * px + r12 * py + r22 * pz
    kpx = k00 * px + k01 * py + k02 * pz
    kpy = k10 * px + k11 * py + k12 * pz
    kpz = k20 * px + k21 * py + k22 * pz
    kux = k00 * ux + k01 * uy + k02 * uz
    kuy = k10 * ux + k11 * uy + k12 * uz
    kuz = k20 * ux + k21 * uy + k22 * uz
    # (3.21): V_t = ¼ pᵀK_t p + ¼ p'ᵀK_t p', V_o = tr(G_o) − tr(G_o R)
    V_t = 0.25 * ((px * kpx + py * kpy + pz * kpz) + (ux * kux + uy * kuy + uz * kuz))
    V_o = tr_g_o - (
        g00 * r00 + g01 * r10 + g02 * r20
        + g10 * r01 + g11 * r11 + g12 * r21
        + g20 * r02 + g21 * r12 + g22 * r22
    )
    # (3.6): m = ½ p' × K_t p' − 2 vex(as(G_o R)), f = −½ (Rᵀ K_t p + K_t p')
    m_ox = 0.5 * ((g20 * r01 + g21 * r11 + g22 * r21) - (g10 * r02 + g11 * r12 + g12 * r22))
    m_oy = 0.5 * ((g00 * r02 + g01 * r12 + g02 * r22) - (g20 * r00 + g21 * r10 + g22 * r20))
    m_oz = 0.5 * ((g10 * r00 + g11 * r10 + g12 * r20) - (g00 * r01 + g01 * r11 + g02 * r21))
    W = (
        0.5 * (uy * kuz - uz * kuy) - 2.0 * m_ox,
        0.5 * (uz * kux - ux * kuz) - 2.0 * m_oy,
        0.5 * (ux * kuy - uy * kux) - 2.0 * m_oz,
        -0.5 * ((r00 * kpx + r10 * kpy + r20 * kpz) + kux),
        -0.5 * ((r01 * kpx + r11 * kpy + r21 * kpz) + kuy),
        -0.5 * ((r02 * kpx + r12 * kpy + r22 * kpz) + kuz),
    )
    return V_t, V_o, W, (ux, uy, uz)


def joint_torque(J: FloatArray, W_0: FloatArray) -> FloatArray:
    """τ = Jᵀ(q) (W⁰)ᵀ (3.9): joint torques [N·m] that emulate a base-frame wrench.

    Args:
        J: spatial Jacobian in the thesis' convention (2.17), twists [ω; v], (6, n).
        W_0: wrench [m; f] in base coordinates (moment about the base origin), (6,).
    Returns:
        (n,) [N·m].
    """
    return J.T.dot(W_0)
