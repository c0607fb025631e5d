"""The SAIP step: one control cycle in the layered order of Fig. 4.5.

1. Impedance / performance layer: spatial spring (3.6)–(3.9), joint damping (3.18),
   Coriolis compensation (3.18), feedforward (3.31), plus an optional upper-layer torque.
2. Safety layer: λ scales the spring (3.23)–(3.24), μ the Coriolis compensation and the
   feedforward (beyond the thesis: their power stays within the kinetic headroom
   E_max − T_K spent over τ_E, `feedforward_scale`), then β the damping (3.27)–(3.28).
   An experiment's injected fault (`fault_injection`) is added after it, above the tanks.
3. Torque limits on the sum with gravity (gravity first), so that what is accounted next
   is what is applied.
4. Passivity layer: the per-joint energy tanks (4.9, `energy_tanks`) book the exact work
   of the torque held over the last period, then gate the saturated active torque against
   a bound of the coming period's outflow. The controller books the torque it last output:
   it assumes the robot held that command until this step (true for a late cycle bridged
   by holding the previous command, as FRI does).
5. Power clamp: the limits and the tanks changed the torque β was computed on, so the
   active torque sent is scaled by α (`power_scale`) to keep its power ≤ P_max; the tanks
   book the scaled torque. A no-op (the same bits) when the power is within P_max.
6. Gravity compensation Ĝ(q) is added last, outside the tanks, when the controller (not the
   robot) compensates it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from saip_common.values import all_finite

from .energy_tanks import EnergyTanks
from .errors import InputError
from .fault_injection import with_fault
from .feedforward import JointReference, feedforward_torque
from .parameters import GravityCompensation, SaipParameters
from .robot_model import RobotModel
from .safety_layer import (
    damping_scale,
    feedforward_scale,
    gravity_power,
    kinetic_energy,
    manipulator_power,
    positive_potential,
    power_scale,
    stiffness_scale,
    total_energy,
)
from .screw import FloatArray, wrench_to_base_rows
from .spatial_spring import CoStiffness, joint_torque, spring_terms

_ORTHONORMAL_TOL = 1e-6


def _ro(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


def _finite(name: str, a: FloatArray) -> FloatArray:
    """``a`` as a float array; InputError unless every element is finite."""
    a = np.asarray(a, dtype=float)
    if not all_finite(a):
        raise InputError(name, a, "not finite")
    return a


def _checked(q: FloatArray, qd: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """q and q̇ as float arrays (`_finite`); InputError unless Δt is finite and > 0 too."""
    q, qd = _finite("q", q), _finite("qd", qd)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise InputError("dt", dt, "must be finite and > 0")
    return q, qd


def _pose_errors(H_td_rows: list[list[float]]) -> tuple[float, float]:
    """‖p_t^d‖ [m] and the rotation angle θ ∈ [0, π] of R_t^d [rad] (tr R = 1 + 2 cos θ),
    from the rows of H_t^d (``H_td.tolist()``)."""
    (r00, _, _, px), (_, r11, _, py), (_, _, r22, pz), _ = H_td_rows
    return math.hypot(px, py, pz), math.acos(max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0))))


def _torque_limits(
    tau_desired: FloatArray, G: FloatArray, limit: FloatArray, neg_limit: FloatArray,
    command_within_limit: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Layer 3: limits on the total torque τ_c + Ĝ, gravity first, so that 0 stays inside the
    active torque's range; with ``command_within_limit`` (the robot adds gravity) τ_c, the
    command sent, also within the limit itself. Returns Ĝ and τ_c limited, and where a limit
    was active (bool)."""
    G_limited = np.minimum(np.maximum(G, neg_limit), limit)
    lower, upper = neg_limit - G_limited, limit - G_limited
    if command_within_limit:  # [−L−Ĝ, L−Ĝ] ∩ [−L, L] still holds 0, since |Ĝ| ≤ L
        lower, upper = np.maximum(lower, neg_limit), np.minimum(upper, limit)
    tau_limited = np.minimum(np.maximum(tau_desired, lower), upper)
    return G_limited, tau_limited, (tau_limited != tau_desired) | (G_limited != G)


def _power_clamp(
    tau: FloatArray, qd: FloatArray, P_max: float, tanks: EnergyTanks | None
) -> tuple[FloatArray, float, float]:
    """Layer 5: the active torque sent, scaled by α (`power_scale`) so that P_cm = τᵀq̇ ≤
    P_max (3.26) whatever the limits and the tanks did to β's torque; scaling toward 0 keeps
    the limits and the tanks' bounds, and the tanks book the scaled torque. Returns τ (the
    same array when α = 1), P_cm and α."""
    P_cm = manipulator_power(tau, qd)
    alpha = power_scale(P_cm, P_max)
    if alpha == 1.0:
        return tau, P_cm, alpha
    tau = alpha * tau
    if tanks is not None:
        tanks.scale_command(alpha)
    return tau, manipulator_power(tau, qd), alpha


@dataclass(frozen=True, slots=True)
class SaipTarget:
    """What the controller tracks.

    Attributes:
        H_d0: desired tool pose H_d^0 in the base frame, (4, 4) [m]; the spring's rest pose.
        joint_reference: joint reference for the feedforward (3.31), or None (no feedforward).
        H_0d: (H_d^0)⁻¹, computed once, so that (3.7) costs one product per cycle.
    """

    H_d0: FloatArray
    joint_reference: JointReference | None = None
    H_0d: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Freeze a copy of H_d0; reject anything that is not a rigid transformation."""
        H = np.array(self.H_d0, dtype=float)
        if H.shape != (4, 4) or not np.all(np.isfinite(H)):
            raise InputError("H_d0", self.H_d0, "need a finite (4, 4) matrix")
        R = H[:3, :3]
        if (
            not np.allclose(R.T @ R, np.eye(3), atol=_ORTHONORMAL_TOL)
            or np.linalg.det(R) <= 0.0
            or not np.array_equal(H[3], (0.0, 0.0, 0.0, 1.0))
        ):
            raise InputError("H_d0", self.H_d0, "not a homogeneous transformation in SE(3)")
        object.__setattr__(self, "H_d0", _ro(H))
        object.__setattr__(self, "H_0d", _ro(pin.SE3(H).inverse().homogeneous))

    @classmethod
    def from_kinematics(cls, H_d0: FloatArray, joint_reference: JointReference | None = None
                        ) -> SaipTarget:
        """A target whose pose is rigid by construction (forward kinematics, ``exp6``), not
        re-checked: a trajectory builds one every cycle. ``H_d0`` is taken, not copied."""
        target = object.__new__(cls)
        object.__setattr__(target, "H_d0", _ro(H_d0))
        object.__setattr__(target, "joint_reference", joint_reference)
        object.__setattr__(target, "H_0d", _ro(pin.SE3(H_d0).inverse().homogeneous))
        return target


class SaipOutput(NamedTuple):
    """Everything one step computed; arrays read-only, torques [N·m], energies [J], power [W].

    A NamedTuple rather than a dataclass: it is built every cycle.

    Attributes:
        tau_applied: the command sent to the joints, tau_tank + tau_gravity, (n,).
        tau_desired: τ_c, the active torque before limits and tanks (with an injected
            fault, `fault_injection`), (n,).
        tau_tank: the active torque sent: τ_c after the limits, the tanks and the power
            clamp; what the tanks book at the next step, (n,).
        tau_gravity: the gravity compensation in the command: Ĝ(q) after the limits when
            the controller compensates gravity, zeros when the robot does, (n,).
        energy_kinetic: T_K (3.19).
        energy_potential: λ V_P_init⁺, the spring's potential after scaling (3.25), with
            V_P_init⁺ = max(V_P_init, 0) (`positive_potential`).
        energy_potential_initial: V_P_init with the initial co-stiffness (3.22); < 0 is possible
            with coupling stiffness.
        energy_total: E_tot = T_K + λ V_P_init⁺ (3.25), ≤ E_max wherever T_K ≤ E_max.
        stiffness_scale: λ (3.24), in [0, 1].
        feedforward_scale: μ, the feedforward energy limiter's scale of Ĉq̇ and τ_FF, in
            [0, 1] (`feedforward_scale`).
        damping_scale: β (3.28), ≥ 1.
        power_scale: α, the power clamp's scale of the active torque sent, in (0, 1] (0 for
            a power that is not finite, `power_scale`).
        power_manipulator: P_cm = tau_tankᵀ q̇ (3.26), the active power sent, ≤ P_max.
        power_manipulator_desired: tau_desiredᵀ q̇, the power before limits, tanks and
            clamp (β bounds it by P_max when the damping can, without a fault).
        power_gravity: P_cg = Ĝ(q)ᵀ q̇ (3.26), of the model's Ĝ, whoever compensates it.
        tank_energy: H_i after this step, which booked the work of the torque held over
            the last period (tau_tank is booked at the next step), (n,).
        tank_depleted: H_i ≤ ε after this step, (n,) bool.
        tank_dissipated: energy dissipated by full tanks since the last reset, (n,).
        torque_saturated: the joint's torque limit was active, (n,) bool.
        tool_pose: H_t^0, (4, 4) [m].
        spring_wrench_tool: spring wrench [m; f] on the tool, tool coordinates, after λ, (6,).
        error_translational: ‖p_t^d‖, distance of tool to desired origin [m].
        error_rotational: rotation angle of R_t^d [rad], in [0, π].
        e_max: E_max of the parameter snapshot this step used [J] (its limit when
            ``energy_limit_enabled``), so a reader never pairs a step with a newer value.
        p_max: P_max of the same snapshot [W] (its limit when ``power_limit_enabled``).
    """

    tau_applied: FloatArray
    tau_desired: FloatArray
    tau_tank: FloatArray
    tau_gravity: FloatArray
    energy_kinetic: float
    energy_potential: float
    energy_potential_initial: float
    energy_total: float
    stiffness_scale: float
    feedforward_scale: float
    damping_scale: float
    power_scale: float
    power_manipulator: float
    power_manipulator_desired: float
    power_gravity: float
    tank_energy: FloatArray
    tank_depleted: FloatArray
    tank_dissipated: FloatArray
    torque_saturated: FloatArray
    tool_pose: FloatArray
    spring_wrench_tool: FloatArray
    error_translational: float
    error_rotational: float
    e_max: float
    p_max: float


@dataclass(frozen=True, slots=True)
class _Derived:
    """Per-parameter-set constants, swapped in one assignment by `set_parameters`."""

    parameters: SaipParameters
    G_init: CoStiffness
    b: FloatArray
    torque_limit: FloatArray
    neg_torque_limit: FloatArray  # −torque_limit, the lower bound
    gravity_by_controller: bool  # gravity_compensation is CONTROLLER
    d_fault: FloatArray | None  # the experiment fixture's gains, None when all are zero
    # `compiled_step.saip_cycle` and its arguments after dt (the tank arrays are updated in
    # place), None: the plain form (`compiled_step.covers`)
    kernel: Callable[..., tuple] | None
    kernel_args: tuple[FloatArray, ...] | None


class SaipController:
    """The SAIP controller: holds the tank state, computes one cycle per `step`.

    Deterministic: the output depends only on the inputs, the parameters and the tank state.
    Call `set_parameters`, `reset_tanks` and `step` from one thread.

    A step that `compiled_step` covers runs there, as one compiled call after Pinocchio;
    ``compiled=False`` keeps every step in the plain form, which that one is tested against.
    """

    def __init__(self, model: RobotModel, parameters: SaipParameters | None = None,
                 compiled: bool = True) -> None:
        """Bind to a robot model; tanks start at ``tank_energy_initial``."""
        params = parameters if parameters is not None else SaipParameters()
        self._model = model
        self._n = model.nv
        self._compiled = compiled
        self._tanks = EnergyTanks(
            np.array(params.tank_energy_initial),
            np.array(params.tank_energy_max),
            params.tank_epsilon,
            params.tank_mode,
        )
        self._derived = self._derive(params)

    @property
    def parameters(self) -> SaipParameters:
        """The parameter snapshot in force."""
        return self._derived.parameters

    @property
    def compiled(self) -> bool:
        """Whether this parameter set's steps run compiled (`compiled_step`), those without a
        joint reference or an upper-layer torque."""
        return self._derived.kernel_args is not None

    @property
    def torque_limit(self) -> FloatArray:
        """Effective per-joint limit of the total torque (parameter or URDF), (n,) [N·m]."""
        return self._derived.torque_limit

    def _derive(self, p: SaipParameters) -> _Derived:
        if len(p.joint_damping) != self._n:
            raise InputError("joint_damping", p.joint_damping, f"model has {self._n} joints")
        urdf_effort = self._model.limits.effort
        limit = np.array(urdf_effort, dtype=float)
        if p.torque_limits:
            given = np.array(p.torque_limits)
            # never above the axis' own limit, whatever was asked
            limit = np.where(given > 0.0, np.minimum(given, urdf_effort), urdf_effort)
        G_init = CoStiffness.from_stiffness(
            np.diag(p.stiffness_translational),
            np.diag(p.stiffness_rotational),
            np.diag(p.stiffness_coupling),
        )
        b, limit = _ro(np.array(p.joint_damping)), _ro(limit)
        neg_limit = _ro(-limit)
        kernel = kernel_args = None
        if self._compiled:
            # Imported with the first controller, not with the package: Numba and the kernel's
            # machine code take 0.6 s to load (0.33 + 0.31 s), which a node spends after its
            # endpoints exist, while discovery runs (`saip_controller.controller_node`).
            from . import compiled_step  # noqa: PLC0415

            if compiled_step.covers(p, G_init.has_coupling):
                form = compiled_step.kernel_parameters(p, float(np.trace(G_init.G_o)))
                kernel = compiled_step.saip_cycle
                kernel_args = (G_init.K_t, G_init.G_o, form.scalars, form.flags, b, limit,
                               neg_limit, *self._tanks.ledger)
        return _Derived(
            parameters=p,
            G_init=G_init,
            b=b,
            torque_limit=limit,
            neg_torque_limit=neg_limit,
            gravity_by_controller=p.gravity_compensation is GravityCompensation.CONTROLLER,
            d_fault=_ro(np.array(p.fault_negative_damping)) if any(p.fault_negative_damping)
            else None,
            kernel=kernel,
            kernel_args=kernel_args,
        )

    def set_parameters(self, parameters: SaipParameters) -> None:
        """Swap the parameters between steps, all at once.

        New capacities, ε and mode apply to the running tanks (energy above a lowered
        capacity is dissipated); new initial energies apply at the next `reset_tanks`.
        """
        derived = self._derive(parameters)
        self._tanks.configure(
            np.array(parameters.tank_energy_max), parameters.tank_epsilon, parameters.tank_mode
        )
        self._derived = derived

    def reset_tanks(self) -> None:
        """Refill every tank to ``tank_energy_initial`` (an explicit operator action); the
        next step books nothing, like the first one after construction."""
        self._tanks.reset(np.array(self._derived.parameters.tank_energy_initial))

    def forget_last_command(self) -> None:
        """The robot did not apply the last command over the last period (its state jumped:
        restarted, stalled, or a gap): the next step books nothing, the tanks keep their
        energy (refilling them would inject energy)."""
        self._tanks.forget_command()

    def _deliver(
        self,
        tau_limited: FloatArray,
        q: FloatArray,
        qd: FloatArray,
        dt: float,
        Minv: FloatArray,
        Cqd: FloatArray,
        G: FloatArray,
        G_limited: FloatArray,
    ) -> tuple[FloatArray, float, float]:
        """Layers 4 and 5 of `step`: the tanks gate the limited torque (or are bypassed), then
        the power clamp scales what they deliver (`_power_clamp`). Returns the active torque
        sent, its power P_cm and the clamp's α."""
        p = self._derived.parameters
        tanks = self._tanks
        if p.tanks_enabled:
            # τ_b: what else the model expects to act over the period
            tau_bias = -Cqd
            if self._derived.gravity_by_controller:
                tau_bias = tau_bias + (G_limited - G)  # gravity the limits left uncompensated
            tau_tank = tanks.exchange(tau_limited, q, qd, dt, Minv, tau_bias)
        else:
            tanks.forget_command()  # the bypassing command is not booked when re-enabled
            tau_tank = tau_limited
        return _power_clamp(
            tau_tank, qd, p.p_max if p.power_limit_enabled else math.inf,
            tanks if p.tanks_enabled else None,
        )

    def _step_compiled(self, q: FloatArray, qd: FloatArray, target: SaipTarget, dt: float,
                       d: _Derived) -> SaipOutput:
        """`step` through `compiled_step.saip_cycle` (``d.kernel``): Pinocchio, then one
        compiled call."""
        H_t0, J, M, Minv, G, Cqd = self._model.cycle_terms(q, qd)
        vectors, booleans, W_t, H_td, energies = d.kernel(
            q, qd, H_t0, J, M, Minv, G, Cqd, target.H_0d, dt, *d.kernel_args)
        for a in (vectors, booleans, W_t, H_t0):
            a.setflags(write=False)
        T_K, V_P, V_P_init, E_tot, lam, mu, beta, alpha, P_cm, P_desired, P_cg = energies
        error_translational, error_rotational = _pose_errors(H_td.tolist())
        p = d.parameters
        return SaipOutput(
            tau_applied=vectors[0],
            tau_desired=vectors[1],
            tau_tank=vectors[2],
            tau_gravity=vectors[3],
            energy_kinetic=T_K,
            energy_potential=V_P,
            energy_potential_initial=V_P_init,
            energy_total=E_tot,
            stiffness_scale=lam,
            feedforward_scale=mu,
            damping_scale=beta,
            power_scale=alpha,
            power_manipulator=P_cm,
            power_manipulator_desired=P_desired,
            power_gravity=P_cg,
            tank_energy=vectors[4],
            tank_depleted=booleans[1],
            tank_dissipated=vectors[5],
            torque_saturated=booleans[0],
            tool_pose=H_t0,
            spring_wrench_tool=W_t,
            error_translational=error_translational,
            error_rotational=error_rotational,
            e_max=p.e_max,
            p_max=p.p_max,
        )

    def step(
        self,
        q: FloatArray,
        qd: FloatArray,
        target: SaipTarget,
        dt: float,
        tau_extra: FloatArray | None = None,
    ) -> SaipOutput:
        """One control cycle (Fig. 4.5).

        Args:
            q: measured joint positions (n,) [rad].
            qd: measured joint velocities (n,) [rad/s].
            target: desired pose and optional joint reference.
            dt: duration Δt > 0 of the coming period [s], over which the tanks predict the
                outflow of the torque returned (the booking of the last period needs none).
            tau_extra: optional upper-layer torque (n,) [N·m]; it goes through the tanks.
        Raises:
            InputError: a shape is wrong or a value is not finite.
        """
        d = self._derived
        p = d.parameters
        q, qd = _checked(q, qd, dt)
        reference = target.joint_reference if p.feedforward_enabled else None
        if d.kernel_args is not None and reference is None and tau_extra is None:
            return self._step_compiled(q, qd, target, dt, d)
        if reference is None:  # one pass of Pinocchio, no snapshot: nothing else sees these
            H_t0, J, M, Minv, G, Cqd = self._model.cycle_terms(q, qd)
            H_t0.setflags(write=False)  # handed out as tool_pose
        else:  # the feedforward (3.31) needs the snapshot with the derivatives (3.32)
            state = self._model.compute(q, qd, derivatives=True)
            H_t0, J, M, Minv, G, Cqd = state.H_t0, state.J, state.M, state.Minv, state.G, state.Cqd

        # 1. impedance / performance layer, with the initial co-stiffness
        H_td = target.H_0d.dot(H_t0)  # (3.7)
        H_td_rows = H_td.tolist()
        V_t, V_o, V_c, W_init = spring_terms(H_td, d.G_init, H_td_rows)  # (3.21), (3.6)
        V_P_init = V_t + V_o + V_c  # (3.20) with the initial co-stiffness (3.22)
        T_K = kinetic_energy(M, qd)  # (3.19)
        # 2. safety layer: λ scales the spring (linear in G), then β the damping
        lam = stiffness_scale(T_K, V_P_init, p.e_max) if p.energy_limit_enabled else 1.0
        W_t = W_init if lam == 1.0 else [lam * w for w in W_init]  # (3.23)
        # τ = Jᵀ (W⁰)ᵀ (3.9), W⁰ the spring's wrench in base coordinates (2.20)
        tau_undamped = joint_torque(J, np.array(wrench_to_base_rows(W_t, H_t0.tolist())))
        # Ĉq̇ (3.18) and τ_FF (3.31), scaled together by μ (`feedforward_scale`)
        tau_ff = feedforward_torque(state, reference) if reference is not None else None
        mu = 1.0
        if p.feedforward_energy_limited and p.energy_limit_enabled:
            P_u = (manipulator_power(Cqd, qd) if p.coriolis_compensation_enabled else 0.0) + (
                manipulator_power(tau_ff, qd) if tau_ff is not None else 0.0)
            mu = feedforward_scale(P_u, T_K, p.e_max, p.feedforward_energy_horizon)
        if p.coriolis_compensation_enabled:  # else the zeros of `coriolis_compensation_torque`
            tau_undamped += Cqd if mu == 1.0 else mu * Cqd
        if tau_ff is not None:
            tau_undamped += tau_ff if mu == 1.0 else mu * tau_ff
        if tau_extra is not None:
            tau_extra = np.asarray(tau_extra, dtype=float)
            if tau_extra.shape != (self._n,) or not np.isfinite(tau_extra).all():
                raise InputError("tau_extra", tau_extra, f"need finite shape ({self._n},)")
            tau_undamped += tau_extra
        P_undamped = manipulator_power(tau_undamped, qd)  # (3.26) without the damping
        b_qd = d.b * qd  # B̄_init q̇ (3.18)
        P_damping_init = float(qd.dot(b_qd))
        beta = (damping_scale(P_undamped, P_damping_init, p.p_max) if p.power_limit_enabled
                else 1.0)
        # −β B̄_init q̇ (3.27; at β = 1 a subtraction, the same bits); an
        # experiment's injected fault joins here: above the tanks, below the safety layer
        tau_desired = with_fault(
            tau_undamped - b_qd if beta == 1.0 else tau_undamped + (-beta) * b_qd, d.d_fault, qd
        )
        # 3. torque limits on τ_c + Ĝ, gravity first: 0 stays inside the active torque's range
        G_limited, tau_limited, saturated = _torque_limits(
            tau_desired, G, d.torque_limit, d.neg_torque_limit, not d.gravity_by_controller
        )
        # 4. passivity layer, 5. power clamp on what they deliver
        tau_tank, P_cm, alpha = self._deliver(tau_limited, q, qd, dt, Minv, Cqd, G, G_limited)
        # 6. gravity outside the tanks: Ĝ when the controller compensates it, else nothing
        tau_gravity = G_limited if d.gravity_by_controller else np.zeros(self._n)
        tau_applied = tau_tank + tau_gravity

        V_P = lam * positive_potential(V_P_init)  # (3.25), a negative V_P_init counted as 0
        W_t = np.array(W_t)
        for a in (tau_applied, tau_desired, tau_tank, tau_gravity, saturated, W_t):
            a.setflags(write=False)
        tank_energy, tank_depleted, tank_dissipated = self._tanks.snapshot()
        error_translational, error_rotational = _pose_errors(H_td_rows)
        return SaipOutput(
            tau_applied=tau_applied,
            tau_desired=tau_desired,
            tau_tank=tau_tank,
            tau_gravity=tau_gravity,
            energy_kinetic=T_K,
            energy_potential=V_P,
            energy_potential_initial=V_P_init,
            energy_total=total_energy(T_K, V_P),
            stiffness_scale=lam,
            feedforward_scale=mu,
            damping_scale=beta,
            power_scale=alpha,
            power_manipulator=P_cm,
            power_manipulator_desired=manipulator_power(tau_desired, qd),
            power_gravity=gravity_power(G, qd),
            tank_energy=tank_energy,
            tank_depleted=tank_depleted,
            tank_dissipated=tank_dissipated,
            torque_saturated=saturated,
            tool_pose=H_t0,
            spring_wrench_tool=W_t,
            error_translational=error_translational,
            error_rotational=error_rotational,
            e_max=p.e_max,
            p_max=p.p_max,
        )
