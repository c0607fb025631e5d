"""The one parameter schema of the SAIP controller: every parameter declared once.

Each field of `SaipParameters` carries its spec (type, default, unit, description, bounds or
allowed values, length, read-only); `SCHEMA` derives from them the validation used here, the
rclpy descriptors of the node (`saip_common.ros`) and the README table. Constructing a
snapshot validates it (per field, then `_check_cross`), so an invalid one cannot exist;
`apply_changes` is all-or-nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from saip_common.schema import ParameterError, ParamType, Schema, param

from .energy_tanks import TankMode


class GravityCompensation(StrEnum):
    """Who adds Ĝ(q) (3.18) to the torque sent to the joints.

    Under FRI the KUKA controller cabinet already adds G(q) to the commanded torque
    (joint-impedance mode with zero stiffness), so the controller must then not add it again.
    """

    CONTROLLER = "controller"
    """The controller adds Ĝ(q) to its command (plain torque-controlled robot)."""
    ROBOT = "robot"
    """The robot adds it itself (KUKA KRC under FRI); the command excludes Ĝ(q)."""

N_JOINTS = 7
"""Joints of the KUKA LWR 4+; the length of every per-joint parameter."""

# Ceilings that refuse absurd magnitudes, not tuning values: with every axis at its URDF
# torque and speed limits the LWR 4+ delivers about 1.7 kW, and its kinetic energy at the
# speed limits reaches about 18 J (the thesis' injury thresholds, 35 J neck fracture
# and 10 kW head impact power, are above both; (3.11), (3.12)).
E_MAX_CEILING = 100.0  # [J] for E_max and each tank's capacity
P_MAX_CEILING = 2_000.0  # [W]
# [N/m] for K_t, a tenth of it [N·m/rad] for K_o: still admits the thesis' runaway stiffness
# (Fig. 6.11: the default raised a thousandfold), refuses typos beyond it.
STIFFNESS_CEILING = 1e6

_D, _B, _S, _A = ParamType.DOUBLE, ParamType.BOOL, ParamType.STRING, ParamType.DOUBLE_ARRAY


def _joints(default: tuple[float, ...], unit: str, description: str, **kw: Any) -> Any:
    return param(default, _A, unit, description, length=N_JOINTS, **kw)


def _axes(default: tuple[float, ...], unit: str, description: str, **kw: Any) -> Any:
    return param(default, _A, unit, description, length=3, **kw)


@dataclass(frozen=True, slots=True)
class SaipParameters:
    """Validated snapshot of all controller parameters (construction validates)."""

    e_max: float = param(
        5.0, _D, "J", "Energy threshold E_max of the energy limiter (3.24): E_tot = T_K + "
        "λ·max(V_P_init, 0) ≤ E_max in every cycle where T_K ≤ E_max, spring off (λ = 0) where "
        "T_K > E_max; μ (feedforward_energy_limited) keeps the model terms from driving T_K "
        "past E_max; external forces can (README).",
        minimum=0.0, minimum_exclusive=True, maximum=E_MAX_CEILING)
    p_max: float = param(
        5.0, _D, "W", "Power threshold P_max: the active torque sent (after limits, tanks and "
        "clamp; gravity compensation excluded) has τᵀq̇ ≤ P_max in every cycle; β (3.28) "
        "raises the damping first.", minimum=0.0, minimum_exclusive=True,
        maximum=P_MAX_CEILING)
    energy_limit_enabled: bool = param(
        True, _B, "", "Scale the spring by λ (3.24): E_tot ≤ E_max where T_K ≤ E_max (see "
        "e_max).")
    power_limit_enabled: bool = param(
        True, _B, "", "Enforce p_max: β (3.28) on the damping, then the power clamp on the "
        "torque sent.")
    stiffness_translational: tuple[float, ...] = _axes(
        (800.0, 800.0, 800.0), "N/m", "Diagonal of K_t (3.4), desired-frame axes.", minimum=0.0,
        maximum=STIFFNESS_CEILING)
    stiffness_rotational: tuple[float, ...] = _axes(
        (30.0, 30.0, 30.0), "N·m/rad", "Diagonal of K_o (3.4), desired-frame axes.",
        minimum=0.0, maximum=STIFFNESS_CEILING / 10.0)
    stiffness_coupling: tuple[float, ...] = _axes(
        (0.0, 0.0, 0.0), "N/rad", "Diagonal of K_c (3.4); K must stay positive semidefinite. "
        "With K_c ≠ 0, V_P_init < 0 is possible far from the target; the energy limiter counts "
        "it as 0.")
    joint_damping: tuple[float, ...] = _joints(
        (10.0, 10.0, 5.0, 5.0, 1.0, 1.0, 0.1), "N·m·s/rad",
        "Initial joint damping b_i, B̄_init = diag(b_i) (3.18).", minimum=0.0, maximum=200.0)
    tanks_enabled: bool = param(
        True, _B, "", "Route every active torque through the energy tanks (4.9).")
    tank_energy_initial: tuple[float, ...] = _joints(
        (2.0,) * N_JOINTS, "J", "Energy H_i of each tank at start and on ~/reset_tanks.",
        minimum=0.0)
    tank_energy_max: tuple[float, ...] = _joints(
        (5.0,) * N_JOINTS, "J", "Capacity of each tank; power flowing into a full tank is "
        "dissipated.", minimum=0.0, minimum_exclusive=True, maximum=E_MAX_CEILING)
    tank_epsilon: float = param(
        0.05, _D, "J", "Threshold ε below which a tank stops giving power (4.9).",
        minimum=0.0, minimum_exclusive=True)
    tank_mode: TankMode = param(
        TankMode.SMOOTH, _S, "", "At H_i ≤ ε: 'hard' cuts the joint (u=0), 'smooth' fades it "
        "as H_i/ε.", choices=TankMode)
    feedforward_enabled: bool = param(
        False, _B, "", "Add the joint-reference feedforward (3.31): feedback on the tracking "
        "errors with the indefinite gain ∂G/∂q, through the tanks; not scaled by λ (README).")
    feedforward_energy_limited: bool = param(
        True, _B, "", "Scale the Coriolis compensation and the feedforward by μ so that "
        "their power into the arm stays ≤ (E_max − T_K)/feedforward_energy_horizon: T_K stays "
        "below E_max and so E_tot ≤ E_max holds while tracking (README); false: the thesis' "
        "unbounded feedforward. Only with energy_limit_enabled.")
    feedforward_energy_horizon: float = param(
        0.01, _D, "s", "Time constant τ_E of the feedforward energy limiter: the kinetic "
        "headroom E_max − T_K is spent at most at the rate headroom/τ_E.",
        minimum=0.001, maximum=10.0)
    coriolis_compensation_enabled: bool = param(
        True, _B, "", "Add Ĉ(q,q̇)q̇ (3.18), through the tanks; not scaled by λ.")
    gravity_compensation: GravityCompensation = param(
        GravityCompensation.ROBOT, _S, "", "Who adds Ĝ(q): 'controller' (in the command) or "
        "'robot' (the KRC under FRI).", choices=GravityCompensation)
    torque_limits: tuple[float, ...] = _joints(
        (0.0,) * N_JOINTS, "N·m", "Per-joint limit of the total torque; 0: the URDF effort "
        "limit of that joint; never above it.", minimum=0.0)
    control_period: float = param(
        0.001, _D, "s", "Control period Δt of the 1 kHz loop.", minimum=0.0,
        minimum_exclusive=True, read_only=True)
    state_timeout: float = param(
        0.01, _D, "s", "No joint state for this long: ERROR, and the next starts a new session "
        "(pose held) unless its stamp continues the stream (newer by at most this); so does "
        "a larger stamp jump.", minimum=0.0,
        minimum_exclusive=True)
    setpoint_timeout: float = param(
        1.0, _D, "s", "This long after a joint trajectory's last point (in the joint states' "
        "clock) its feedforward stops; its pose stays held; 0: never.", minimum=0.0)
    fault_negative_damping: tuple[float, ...] = _joints(
        (0.0,) * N_JOINTS, "N·m·s/rad", "EXPERIMENT FIXTURE (Figs 6.11–6.14): a faulty upper "
        "layer adds +d_i·q̇_i after the safety layer, through the tanks "
        "(`core.fault_injection`); 0: no fault.", minimum=0.0)
    robot_description_file: str = param(
        "", _S, "", "URDF of the robot; empty: the LWR 4+ of the lwr_description package.",
        read_only=True)

    def __post_init__(self) -> None:
        """Coerce and validate each field, then the rules across fields."""
        SCHEMA.check(self)


def _check_cross(p: SaipParameters) -> None:
    """Rules across parameters."""
    for axis, (k_o, k_t, k_c) in enumerate(
        zip(p.stiffness_rotational, p.stiffness_translational, p.stiffness_coupling, strict=True)
    ):
        if k_c * k_c > k_o * k_t:
            raise ParameterError(
                "stiffness_coupling", p.stiffness_coupling,
                f"K (3.4) not positive semidefinite on axis {axis}: "
                f"K_c² = {k_c * k_c} > K_o·K_t = {k_o * k_t}",
            )
    for i, (h0, h_max) in enumerate(zip(p.tank_energy_initial, p.tank_energy_max, strict=True)):
        if h0 > h_max:
            raise ParameterError("tank_energy_initial", p.tank_energy_initial,
                                 f"joint {i}: initial {h0} J > tank_energy_max {h_max} J")
        if p.tank_epsilon >= h0:
            raise ParameterError("tank_epsilon", p.tank_epsilon,
                                 f"must be < tank_energy_initial of joint {i} ({h0} J)")
    if p.state_timeout < p.control_period:
        raise ParameterError("state_timeout", p.state_timeout,
                             f"must be ≥ control_period {p.control_period} s")


#: The schema: specs in declaration order, validation, rclpy descriptors, README table.
SCHEMA: Schema[SaipParameters] = Schema(SaipParameters, _check_cross)


def apply_changes(
    snapshot: SaipParameters, changes: Mapping[str, object], allow_read_only: bool = False
) -> SaipParameters:
    """A new snapshot with all changes applied, or ParameterError and no change at all."""
    return SCHEMA.with_changes(snapshot, changes, allow_read_only)
