"""The SAIP step: one control cycle in the layered order of Fig. 4.5.

1. Impedance / performance layer: spatial spring (3.6)–(3.9), joint damping (3.18),
   Coriolis compensation (3.18), feedforward (3.31), plus an optional upper-layer torque.
2. Safety layer: λ scales the spring (3.23)–(3.24), then β the damping (3.27)–(3.28).
   An experiment's injected fault (`fault_injection`) is added after it, above the tanks.
3. Torque limits on the sum with gravity (gravity first), so that what is accounted next
   is what is applied.
4. Passivity layer: the per-joint energy tanks (4.9, `energy_tanks`) book the exact work
   of the torque held over the last period, then gate the saturated active torque against
   a bound of the coming period's outflow. The controller books the torque it last output:
   it assumes the robot held that command until this step (true for a late cycle bridged
   by holding the previous command, as FRI does).
5. Gravity compensation Ĝ(q) is added last, outside the tanks, when the controller (not the
   robot) compensates it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .damping_compensation import (
    GravityCompensation,
    coriolis_compensation_torque,
    damping_torque,
    gravity_compensation_torque,
)
from .energy_tanks import EnergyTanks
from .errors import InputError
from .fault_injection import with_fault
from .feedforward import JointReference, feedforward_torque
from .parameters import SaipParameters
from .robot_model import RobotModel
from .safety_layer import (
    damping_scale,
    gravity_power,
    kinetic_energy,
    manipulator_power,
    stiffness_scale,
    total_energy,
)
from .screw import FloatArray, inverse_homogeneous, wrench_to_base
from .spatial_spring import CoStiffness, elastic_wrench, joint_torque, potential_energy

_ORTHONORMAL_TOL = 1e-6


def _ro(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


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
        object.__setattr__(self, "H_0d", _ro(inverse_homogeneous(H)))


class SaipOutput(NamedTuple):
    """Everything one step computed; arrays read-only, torques [N·m], energies [J], power [W].

    A NamedTuple rather than a dataclass: it is built every cycle.

    Attributes:
        tau_applied: the command sent to the joints: tau_tank plus Ĝ(q) when the controller
            compensates gravity (excludes gravity when the robot does), (n,).
        tau_desired: τ_c, the active torque before limits and tanks (with an injected
            fault, `fault_injection`), (n,).
        tau_tank: the active torque the tanks delivered and accounted for, (n,).
        tau_gravity: the model's G(q), whoever compensates it, (n,).
        energy_kinetic: T_K (3.19).
        energy_potential: λ V_Pi, the spring's potential after scaling (3.25).
        energy_potential_initial: V_Pi with the initial co-stiffness (3.22).
        energy_total: E_tot = T_K + λ V_Pi (3.25).
        stiffness_scale: λ (3.24), in [0, 1].
        damping_scale: β (3.28), ≥ 1.
        power_manipulator: P_cm after β (3.26), of all tank-routed torques before limits.
        power_gravity: P_cg = G(q)ᵀ q̇ (3.26).
        tank_energy: H_i after this step, which booked the work of the torque held over
            the last period (tau_tank is booked at the next step), (n,).
        tank_depleted: H_i ≤ ε after this step, (n,) bool.
        tank_dissipated: energy dissipated by full tanks since the last reset, (n,).
        torque_saturated: the joint's torque limit was active, (n,) bool.
        tool_pose: H_t^0, (4, 4) [m].
        spring_wrench_tool: spring wrench [m; f] on the tool, tool coordinates, after λ, (6,).
        error_translational: ‖p_t^d‖, distance of tool to desired origin [m].
        error_rotational: rotation angle of R_t^d [rad], in [0, π].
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
    damping_scale: float
    power_manipulator: float
    power_gravity: float
    tank_energy: FloatArray
    tank_depleted: FloatArray
    tank_dissipated: FloatArray
    torque_saturated: FloatArray
    tool_pose: FloatArray
    spring_wrench_tool: FloatArray
    error_translational: float
    error_rotational: float


@dataclass(frozen=True, slots=True)
class _Derived:
    """Per-parameter-set constants, swapped in one assignment by `set_parameters`."""

    parameters: SaipParameters
    G_i: CoStiffness
    b: FloatArray
    torque_limit: FloatArray
    d_fault: FloatArray | None  # the experiment fixture's gains, None when all are zero


class SaipController:
    """The SAIP controller: holds the tank state, computes one cycle per `step`.

    Deterministic: the output depends only on the inputs, the parameters and the tank state.
    Call `set_parameters`, `reset_tanks` and `step` from one thread.
    """

    def __init__(self, model: RobotModel, parameters: SaipParameters | None = None) -> None:
        """Bind to a robot model; tanks start at ``tank_energy_initial``."""
        params = parameters if parameters is not None else SaipParameters()
        self._model = model
        self._n = model.nv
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
            limit = np.where(given > 0.0, given, urdf_effort)
        return _Derived(
            parameters=p,
            G_i=CoStiffness.from_stiffness(
                np.diag(p.stiffness_translational),
                np.diag(p.stiffness_rotational),
                np.diag(p.stiffness_coupling),
            ),
            b=_ro(np.array(p.joint_damping)),
            torque_limit=_ro(limit),
            d_fault=_ro(np.array(p.fault_negative_damping)) if any(p.fault_negative_damping)
            else None,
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
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if not np.isfinite(q).all():
            raise InputError("q", q, "not finite")
        if not np.isfinite(qd).all():
            raise InputError("qd", qd, "not finite")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError("dt", dt, "must be finite and > 0")
        reference = target.joint_reference if p.feedforward_enabled else None
        state = self._model.compute(q, qd, derivatives=reference is not None)

        # 1. impedance / performance layer, with the initial co-stiffness
        H_td = target.H_0d @ state.H_t0
        V_Pi = potential_energy(H_td, d.G_i).V_P
        W_i = elastic_wrench(H_td, d.G_i)
        T_K = kinetic_energy(state.M, qd)
        # 2. safety layer: λ scales the spring (linear in G), then β the damping
        lam = stiffness_scale(T_K, V_Pi, p.e_max) if p.energy_limit_enabled else 1.0
        W_t = W_i if lam == 1.0 else lam * W_i
        tau_undamped = joint_torque(state.J, wrench_to_base(W_t, state.H_t0))
        tau_undamped += coriolis_compensation_torque(state.Cqd, p.coriolis_compensation_enabled)
        if reference is not None:
            tau_undamped += feedforward_torque(state, reference)
        if tau_extra is not None:
            tau_extra = np.asarray(tau_extra, dtype=float)
            if tau_extra.shape != (self._n,) or not np.isfinite(tau_extra).all():
                raise InputError("tau_extra", tau_extra, f"need finite shape ({self._n},)")
            tau_undamped += tau_extra
        P_undamped = manipulator_power(tau_undamped, qd)
        P_damping_i = float(qd @ (d.b * qd))
        beta = damping_scale(P_undamped, P_damping_i, p.p_max) if p.power_limit_enabled else 1.0
        # (an experiment's injected fault joins here: above the tanks, below the safety layer)
        tau_desired = with_fault(tau_undamped + damping_torque(d.b, qd, beta), d.d_fault, qd)
        # 3. torque limits on τ_c + Ĝ, gravity first: 0 stays inside the active torque's range
        limit = d.torque_limit
        G = state.G
        G_limited = np.minimum(np.maximum(G, -limit), limit)
        tau_limited = np.minimum(np.maximum(tau_desired, -limit - G_limited), limit - G_limited)
        saturated = (tau_limited != tau_desired) | (G_limited != G)
        # 4. passivity layer; τ_b: what else the model expects to act over the period
        tanks = self._tanks
        tau_gravity = gravity_compensation_torque(G_limited, p.gravity_compensation)
        if p.tanks_enabled:
            tau_bias = -state.Cqd
            if p.gravity_compensation is GravityCompensation.CONTROLLER:
                tau_bias = tau_bias + (G_limited - G)  # gravity the limits left uncompensated
            tau_tank = tanks.exchange(tau_limited, q, qd, dt, state.Minv, tau_bias)
        else:
            tanks.forget_command()  # the bypassing command is not booked when re-enabled
            tau_tank = tau_limited
        # 5. gravity outside the tanks
        tau_applied = tau_tank + tau_gravity

        p_td = H_td[:3, 3].tolist()
        cos_angle = 0.5 * (H_td[0, 0] + H_td[1, 1] + H_td[2, 2] - 1.0)
        return SaipOutput(
            tau_applied=_ro(tau_applied),
            tau_desired=_ro(tau_desired),
            tau_tank=_ro(tau_tank),
            tau_gravity=G,
            energy_kinetic=T_K,
            energy_potential=lam * V_Pi,
            energy_potential_initial=V_Pi,
            energy_total=total_energy(T_K, lam * V_Pi),
            stiffness_scale=lam,
            damping_scale=beta,
            power_manipulator=P_undamped - beta * P_damping_i,
            power_gravity=gravity_power(G, qd),
            tank_energy=_ro(tanks.energy.copy()),
            tank_depleted=_ro(tanks.depleted),
            tank_dissipated=_ro(tanks.dissipated.copy()),
            torque_saturated=_ro(saturated),
            tool_pose=state.H_t0,
            spring_wrench_tool=_ro(W_t),
            error_translational=math.hypot(*p_td),
            error_rotational=math.acos(max(-1.0, min(1.0, float(cos_angle)))),
        )
