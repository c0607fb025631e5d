"""Layers 1–6 of the SAIP step (`saip_step`) after Pinocchio, as one Numba-compiled call.

Why: on 7-vectors, numpy's and Python's cost per call is most of the plain step (about 70 of
its 80 µs here; Pinocchio takes 11), and the step sits on the live loop's critical path,
between a state and its command (docs/performance.md, "The step compiled").

The arithmetic is the plain form's; only the matrix products sum in another order (loops
here, BLAS there), so the two agree to rounding. These laws are the plain modules' functions,
compiled as they are: λ (3.24), μ, β (3.28) and α (`safety_layer`), the spring's potential
and wrench (3.21), (3.6) (`spatial_spring.uncoupled_terms`), the wrench's change of
coordinates (3.9) (`screw`) and the tanks' root of the outflow bound (`energy_tanks`). Written
again here, as loops on arrays: the products and T_K (3.19) of `SaipController.step`,
`_torque_limits`, `_power_clamp`, and `EnergyTanks.exchange` with its booking and its law
(4.9) (`tank_torque`). test_compiled_step checks this form against the plain one, field by
field, over random runs that visit every branch.

It covers what the live loop runs: no feedforward, no coupling stiffness, no injected fault,
no upper-layer torque. `SaipController` takes the plain form for those (`covers`).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from . import energy_tanks, safety_layer, screw, spatial_spring
from .energy_tanks import TankMode
from .parameters import GravityCompensation, SaipParameters
from .screw import FloatArray


def _cache_dir() -> str:
    """Where Numba keeps the compiled kernel: a directory named by the digest of every source
    compiled into it. Numba's own cache checks only the kernel's file, so an edit of a law in
    another module would otherwise run the old machine code."""
    sources = b"".join(Path(m.__file__).read_bytes()
                       for m in (energy_tanks, safety_layer, screw, spatial_spring))
    digest = hashlib.sha256(sources + Path(__file__).read_bytes()).hexdigest()[:16]
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "saip_controller")
    return os.path.join(base, f"compiled_step-{digest}")


_CACHE_DIR = _cache_dir()


def _compile(function: Callable, signature: tuple | None = None) -> Callable:
    """``numba.njit``, cached in `_cache_dir`; with a signature, compiled (or loaded) now
    and for those types only, so that no step of the loop ever waits for a compilation."""
    default, numba.config.CACHE_DIR = numba.config.CACHE_DIR, _CACHE_DIR
    try:
        if signature is None:
            return numba.njit(cache=True, nogil=True)(function)
        return numba.njit(signature, cache=True, nogil=True)(function)
    finally:
        numba.config.CACHE_DIR = default


_stiffness_scale = _compile(safety_layer.stiffness_scale)
_feedforward_scale = _compile(safety_layer.feedforward_scale)
_damping_scale = _compile(safety_layer.damping_scale)
_power_scale = _compile(safety_layer.power_scale)
_spring = _compile(spatial_spring.uncoupled_terms)
_wrench_to_base = _compile(screw.wrench_to_base_rows)
_largest_scale = _compile(energy_tanks._largest_scale)

# The switches of `KernelParameters.flags`, in this order.
_ENERGY_LIMIT, _POWER_LIMIT, _CORIOLIS, _FEEDFORWARD_LIMITED, _TANKS, _GRAVITY_BY_CONTROLLER, \
    _SMOOTH = range(7)


class KernelParameters(NamedTuple):
    """The scalars and switches of one parameter set in the kernel's shape, built once per
    set (`kernel_parameters`); its arrays (K_t, G_o, B̄_init, the limits) go as they are."""

    scalars: FloatArray  # tr(G_o) [N·m/rad], E_max [J], P_max [W], τ_E [s], ε [J]
    flags: NDArray[np.int8]  # indexed by the _ENERGY_LIMIT, … constants


def covers(p: SaipParameters, has_coupling: bool) -> bool:
    """Whether the compiled form computes this parameter set's steps (with no joint
    reference and no upper-layer torque, which `SaipController.step` checks per call)."""
    return not (has_coupling or any(p.fault_negative_damping))


def kernel_parameters(p: SaipParameters, tr_G_o: float) -> KernelParameters:
    """The kernel's form of a parameter set, tr(G_o) of its initial co-stiffness [N·m/rad]."""
    flags = np.zeros(7, dtype=np.int8)
    flags[_ENERGY_LIMIT] = p.energy_limit_enabled
    flags[_POWER_LIMIT] = p.power_limit_enabled
    flags[_CORIOLIS] = p.coriolis_compensation_enabled
    flags[_FEEDFORWARD_LIMITED] = p.feedforward_energy_limited
    flags[_TANKS] = p.tanks_enabled
    flags[_GRAVITY_BY_CONTROLLER] = p.gravity_compensation is GravityCompensation.CONTROLLER
    flags[_SMOOTH] = TankMode(p.tank_mode) is TankMode.SMOOTH
    scalars = np.array((tr_G_o, p.e_max, p.p_max, p.feedforward_energy_horizon, p.tank_epsilon),
                       dtype=float)
    for a in (scalars, flags):
        a.setflags(write=False)
    return KernelParameters(scalars=scalars, flags=flags)


@_compile
def _dot(a: FloatArray, b: FloatArray) -> float:
    """aᵀb as a loop: Numba's ``np.dot`` needs SciPy's BLAS."""
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@_compile
def _product(A: FloatArray, x: FloatArray) -> FloatArray:
    """A x as a loop (see `_dot`)."""
    y = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        y[i] = s
    return y


@_compile
def _rows(A: FloatArray) -> tuple[tuple[float, float, float, float], ...]:
    """A (4, 4) array as the tuple of its rows, the plain form's ``tolist()``."""
    return ((A[0, 0], A[0, 1], A[0, 2], A[0, 3]), (A[1, 0], A[1, 1], A[1, 2], A[1, 3]),
            (A[2, 0], A[2, 1], A[2, 2], A[2, 3]), (A[3, 0], A[3, 1], A[3, 2], A[3, 3]))


@_compile
def _mat3(A: FloatArray) -> screw.Mat3:
    """A (3, 3) array as a `screw.Mat3`, the plain form's `screw.mat3`."""
    return ((A[0, 0], A[0, 1], A[0, 2]), (A[1, 0], A[1, 1], A[1, 2]),
            (A[2, 0], A[2, 1], A[2, 2]))


@_compile
def _torque_limits(tau_desired: FloatArray, G: FloatArray, limit: FloatArray,
                   neg_limit: FloatArray, command_within_limit: bool,
                   saturated: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray]:
    """`saip_step._torque_limits` per joint: returns Ĝ and τ_c limited, fills ``saturated``."""
    n = G.size
    G_limited, tau_limited = np.empty(n), np.empty(n)
    for j in range(n):
        g = min(max(G[j], neg_limit[j]), limit[j])
        lower, upper = neg_limit[j] - g, limit[j] - g
        if command_within_limit:
            lower, upper = max(lower, neg_limit[j]), min(upper, limit[j])
        t = min(max(tau_desired[j], lower), upper)
        G_limited[j], tau_limited[j] = g, t
        saturated[j] = t != tau_desired[j] or g != G[j]
    return G_limited, tau_limited


@_compile
def _exchange(H: FloatArray, D: FloatArray, H_max: FloatArray, tau_last: FloatArray,
              q_last: FloatArray, tau_c: FloatArray, q: FloatArray, qd: FloatArray, dt: float,
              Minv: FloatArray, tau_bias: FloatArray, epsilon: float, smooth: bool
              ) -> FloatArray:
    """`EnergyTanks.exchange` on the `TankLedger` arrays, in place: book the held torque's
    work, then gate the new torque by (4.9) against the bound W̄_i(σ_i) (module docstring of
    `energy_tanks`). Returns the torque the tanks deliver."""
    n = q.size
    booking = not math.isnan(q_last[0])
    for i in range(n):
        H_i = H[i] - tau_last[i] * (q[i] - q_last[i]) if booking else H[i]
        if H_i > H_max[i]:  # inflow into a full tank is dissipated
            D[i] += H_i - H_max[i]
            H_i = H_max[i]
        H[i] = H_i
    Minv_tau = _product(Minv, tau_c)
    Minv_abs_tau = _product(np.abs(Minv), np.abs(tau_c))
    Minv_bias = _product(Minv, tau_bias)
    dt2 = dt * dt
    tau = np.empty(n)
    for i in range(n):
        tau_i, H_i = tau_c[i], H[i]
        own = Minv[i, i] * tau_i * tau_i  # c_ii ≥ 0
        coupled = 0.5 * (tau_i * Minv_tau[i] + abs(tau_i) * Minv_abs_tau[i]) - own
        x_i = tau_i * Minv_bias[i]
        A_i = dt2 * own
        B_i = dt * tau_i * qd[i] + dt2 * ((x_i if x_i >= 0.0 else 0.5 * x_i) + coupled)
        outflow = A_i + B_i  # W̄_i(1)
        if H_i > epsilon:  # (4.9): σ_i = 1
            tau[i] = _largest_scale(A_i, B_i, H_i) * tau_i if outflow > H_i else tau_i
            continue
        if outflow < 0.0:  # (4.9): energy flows back, `tank_torque`
            s = 1.0
        elif not smooth or H_i <= 0.0:
            s = 0.0
        else:
            s = H_i / epsilon
        H_free = 0.0 if H_i < 0.0 else H_i
        if s > 0.0 and A_i * s * s + B_i * s > H_free:  # would overdraw: cap at H_i
            s = _largest_scale(A_i, B_i, H_free)
        tau[i] = s * tau_i
    tau_last[:] = tau
    q_last[:] = q
    return tau


@_compile
def _vectors(tau_tank: FloatArray, tau_desired: FloatArray, tau_gravity: FloatArray,
             H: FloatArray, D: FloatArray) -> FloatArray:
    """The output's vectors as the rows of one array: τ_applied = τ_tank + τ_gravity."""
    vectors = np.empty((6, H.size))
    vectors[0] = tau_tank + tau_gravity
    vectors[1] = tau_desired
    vectors[2] = tau_tank
    vectors[3] = tau_gravity
    vectors[4] = H
    vectors[5] = D
    return vectors


def _saip_cycle(
    q: FloatArray, qd: FloatArray, H_t0: FloatArray, J: FloatArray, M: FloatArray,
    Minv: FloatArray, G: FloatArray, Cqd: FloatArray, H_0d: FloatArray, dt: float,
    K_t: FloatArray, G_o: FloatArray, scalars: FloatArray, flags: NDArray[np.int8],
    b: FloatArray, limit: FloatArray, neg_limit: FloatArray,
    H: FloatArray, D: FloatArray, H_max: FloatArray, tau_last: FloatArray, q_last: FloatArray,
) -> tuple[FloatArray, NDArray[np.bool_], FloatArray, FloatArray, tuple[float, ...]]:
    """One step after Pinocchio, in `SaipController.step`'s order; books and gates the tank
    arrays (`TankLedger`) in place.

    Returns (vectors, booleans, W_t, H_td, energies): vectors (6, n) are τ_applied,
    τ_desired, τ_tank, τ_gravity, H and D after the step; booleans (2, n) saturated and
    depleted; W_t the spring's wrench after λ (6,); H_td (4, 4); energies the floats
    T_K, λV_P_init⁺, V_P_init, E_tot, λ, μ, β, α, P_cm, P_desired, P_cg.
    """
    n = q.size
    tr_G_o, e_max, p_max, horizon, epsilon = scalars[0], scalars[1], scalars[2], scalars[3], \
        scalars[4]
    by_controller = flags[_GRAVITY_BY_CONTROLLER] != 0
    # 1. impedance layer: H_t^d = (H_d^0)⁻¹ H_t^0 (3.7), the spring (3.21), (3.6), T_K (3.19)
    H_td = np.empty((4, 4))
    for j in range(4):
        H_td[:, j] = _product(H_0d, H_t0[:, j])
    V_t, V_o, W_init, _ = _spring(_rows(H_td), _mat3(K_t), _mat3(G_o), tr_G_o)
    V_P_init = V_t + V_o + 0.0  # (3.20), V_c = 0
    T_K = 0.5 * _dot(_product(M.T, qd), qd)
    # 2. safety layer: λ (3.23), (3.24), τ = Jᵀ(W⁰)ᵀ (3.9), μ, β (3.27), (3.28)
    lam = _stiffness_scale(T_K, V_P_init, e_max) if flags[_ENERGY_LIMIT] else 1.0
    W_t = W_init
    if lam != 1.0:
        W_t = (lam * W_init[0], lam * W_init[1], lam * W_init[2], lam * W_init[3],
               lam * W_init[4], lam * W_init[5])
    tau_undamped = _product(J.T, np.array(_wrench_to_base(W_t, _rows(H_t0))))
    mu = 1.0
    if flags[_FEEDFORWARD_LIMITED] and flags[_ENERGY_LIMIT]:
        P_u = (_dot(Cqd, qd) if flags[_CORIOLIS] else 0.0) + 0.0
        mu = _feedforward_scale(P_u, T_K, e_max, horizon)
    if flags[_CORIOLIS]:
        tau_undamped += Cqd if mu == 1.0 else mu * Cqd
    b_qd = b * qd
    beta = 1.0
    if flags[_POWER_LIMIT]:
        beta = _damping_scale(_dot(tau_undamped, qd), _dot(qd, b_qd), p_max)
    tau_desired = tau_undamped - b_qd if beta == 1.0 else tau_undamped + (-beta) * b_qd
    # 3. torque limits on τ_c + Ĝ, gravity first
    booleans = np.empty((2, n), dtype=np.bool_)
    G_limited, tau_limited = _torque_limits(tau_desired, G, limit, neg_limit,
                                            not by_controller, booleans[0])
    # 4. passivity layer, 5. power clamp on what it delivers (`_power_clamp`)
    if flags[_TANKS]:
        tau_bias = -Cqd
        if by_controller:
            tau_bias = tau_bias + (G_limited - G)  # gravity the limits left uncompensated
        tau_tank = _exchange(H, D, H_max, tau_last, q_last, tau_limited, q, qd, dt, Minv,
                             tau_bias, epsilon, flags[_SMOOTH] != 0)
    else:
        q_last[:] = math.nan  # the bypassing command is not booked when re-enabled
        tau_tank = tau_limited
    P_cm = _dot(tau_tank, qd)
    alpha = _power_scale(P_cm, p_max if flags[_POWER_LIMIT] else math.inf)
    if alpha != 1.0:
        tau_tank = alpha * tau_tank
        if flags[_TANKS]:
            tau_last *= alpha
        P_cm = _dot(tau_tank, qd)
    # 6. gravity outside the tanks
    vectors = _vectors(tau_tank, tau_desired, G_limited if by_controller else np.zeros(n), H, D)
    booleans[1] = H <= epsilon  # noqa: SIM300 - H is the thesis symbol
    V_P = lam * (V_P_init if V_P_init > 0.0 else 0.0)  # (3.25)
    energies = (T_K, V_P, V_P_init, T_K + V_P, lam, mu, beta, alpha, P_cm,
                _dot(tau_desired, qd), _dot(G, qd))
    return vectors, booleans, np.array(W_t), H_td, energies


_IN1 = numba.types.Array(numba.float64, 1, "A", readonly=True)
_IN2 = numba.types.Array(numba.float64, 2, "A", readonly=True)
_OUT1 = numba.types.Array(numba.float64, 1, "A")
saip_cycle = _compile(_saip_cycle, (
    _IN1, _IN1, _IN2, _IN2, _IN2, _IN2, _IN1, _IN1, _IN2, numba.float64,
    _IN2, _IN2, _IN1, numba.types.Array(numba.int8, 1, "A", readonly=True), _IN1, _IN1, _IN1,
    _OUT1, _OUT1, _IN1, _OUT1, _OUT1,
))
"""The step after Pinocchio (`_saip_cycle`), for float64 arrays of any layout."""
