"""The one parameter schema of the simulator node: names, types, defaults, units, bounds.

Each field of ``SimParameters`` carries a ``ParamSpec`` in its metadata; ``SCHEMA.specs``
lists them in declaration order. The ROS node builds its rclpy ``ParameterDescriptor`` s
(description, read-only flag, ranges) from these specs and validates a whole snapshot with
``SimParameters.from_mapping``; the ROS-free core uses the same validation. Axis limits are not
parameters: they are read from the URDF (see ``lwr_sim.world.read_joint_limits``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from saip_common.schema import ParameterError, ParamType, Schema, param

N_JOINTS = 7


_D, _I, _B, _S, _A = (ParamType.DOUBLE, ParamType.INTEGER, ParamType.BOOL, ParamType.STRING,
                      ParamType.DOUBLE_ARRAY)
_ZEROS = (0.0,) * N_JOINTS


def _param(*args: Any, read_only: bool = True, **kw: Any) -> Any:
    """A schema field; the simulator's parameters are fixed at start-up unless marked."""
    return param(*args, read_only=read_only, **kw)


@dataclass(frozen=True)
class SimParameters:
    """A validated snapshot of all simulator parameters (construction validates)."""

    cycle_time: float = _param(
        0.001, _D, "s", "FRI cycle: one state out, one torque command in (FRI: 1 ms to 100 ms).",
        minimum=0.001, maximum=0.1)
    physics_substeps: int = _param(
        1, _I, "1", "MuJoCo steps per cycle; timestep = cycle_time / physics_substeps.",
        minimum=1, maximum=100)
    integrator: str = _param(
        "implicitfast", _S, "", "MuJoCo integrator (implicitfast: damping integrated implicitly; "
        "RK4: best energy conservation).", allowed=("implicitfast", "RK4", "Euler"))
    clock_mode: str = _param(
        "realtime", _S, "", "realtime: cycles paced by the wall clock, late commands are missed; "
        "lockstep: each cycle waits for the command answering the last state.",
        allowed=("realtime", "lockstep"))
    pause_at_cycle: int = _param(
        -1, _I, "cycle", "Pause by itself right after publishing the state of this cycle "
        "(stamp = cycle × cycle_time; cycles count from start or ~/reset), as ~/pause would; "
        "-1: never. Lets a client stop at an exact cycle however late its own calls arrive.",
        minimum=-1, read_only=False)
    lockstep_timeout: float = _param(
        1.0, _D, "s", "lockstep: wall time to wait for a command before the cycle counts as "
        "missed.", minimum=0.001, maximum=60.0, read_only=False)
    lockstep_readers: int = _param(
        0, _I, "1", "lockstep, DDS link: the first state after state 0 goes out only once "
        "joint_states has this many readers matched, so that none of them misses it; 0: at "
        "once. For a driver that starts its readers after the simulator: a reader its own "
        "graph shows may not be matched here yet (discovery is per pair of processes).",
        minimum=0, maximum=100)
    answer_poll: float = _param(
        0.0004, _D, "s", "realtime: how long after a state the cycle thread polls for its "
        "answer (yielding the CPU between polls) before it sleeps on it, while the controller "
        "answers (not after an unanswered state): the answer comes within a few hundred µs, "
        "and a CPU that halted meanwhile costs this VM tens of µs to wake, with its caches "
        "(docs/performance.md, \"The simulator polls for its answer\"); the poll costs CPU "
        "only while the answer is on its way. 0: sleep at once.",
        minimum=0.0, maximum=0.001, read_only=False)
    gravity_by_robot: bool = _param(
        True, _B, "", "Add G(q) to the commanded torque, as the KRC does under FRI torque "
        "control; the sum saturates at the axis effort limits.")
    joint_damping: tuple[float, ...] = _param(
        _ZEROS, _A, "N*m*s/rad", "Viscous joint damping per joint (ideal joints: 0).",
        minimum=0.0, maximum=100.0, length=N_JOINTS)
    joint_friction: tuple[float, ...] = _param(
        _ZEROS, _A, "N*m", "Coulomb joint friction per joint (ideal joints: 0).",
        minimum=0.0, maximum=50.0, length=N_JOINTS)
    brake_torque_ratio: float = _param(
        1.0, _D, "1", "Brake holding torque in the safe state, as a fraction of each axis' "
        "effort limit.", minimum=0.1, maximum=2.0)
    max_consecutive_misses: int = _param(
        10, _I, "cycles", "Consecutive cycles without a timely command (each bridged by "
        "holding the last command) before falling back to monitor mode and braking.",
        minimum=1, maximum=1000)
    command_mode_entry_cycles: int = _param(
        100, _I, "cycles", "Consecutive cycles of quality >= OK needed to (re-)enter command "
        "mode.", minimum=1, maximum=100000)
    quality_window: int = _param(
        100, _I, "cycles", "Cycles over which answer rate, latency and jitter are computed "
        "(FRI: last 100 packets); latency and jitter of the answers in time (a late one is a "
        "miss).", minimum=10, maximum=10000)
    quality_drop_level: str = _param(
        "UNACCEPTABLE", _S, "", "In command mode, a quality at or below this level forces "
        "monitor mode and brakes.", allowed=("UNACCEPTABLE", "BAD"))
    answer_rate_perfect: float = _param(
        0.99, _D, "1", "Minimum answer rate for PERFECT.", minimum=0.0, maximum=1.0)
    answer_rate_ok: float = _param(
        0.95, _D, "1", "Minimum answer rate for OK.", minimum=0.0, maximum=1.0)
    answer_rate_bad: float = _param(
        0.80, _D, "1", "Minimum answer rate for BAD (below: UNACCEPTABLE).",
        minimum=0.0, maximum=1.0)
    latency_perfect: float = _param(
        0.3, _D, "cycle", "Maximum mean latency for PERFECT, as a fraction of cycle_time.",
        minimum=0.0, maximum=1.0)
    latency_ok: float = _param(
        0.6, _D, "cycle", "Maximum mean latency for OK, as a fraction of cycle_time.",
        minimum=0.0, maximum=1.0)
    latency_bad: float = _param(
        0.9, _D, "cycle", "Maximum mean latency for BAD, as a fraction of cycle_time.",
        minimum=0.0, maximum=1.0)
    jitter_perfect: float = _param(
        0.1, _D, "cycle", "Maximum latency standard deviation for PERFECT, fraction of "
        "cycle_time.", minimum=0.0, maximum=1.0)
    jitter_ok: float = _param(
        0.2, _D, "cycle", "Maximum latency standard deviation for OK, fraction of cycle_time.",
        minimum=0.0, maximum=1.0)
    jitter_bad: float = _param(
        0.4, _D, "cycle", "Maximum latency standard deviation for BAD, fraction of cycle_time.",
        minimum=0.0, maximum=1.0)
    limit_monitoring: bool = _param(
        True, _B, "", "Like the KRC, stop (monitor mode, brakes) when a joint exceeds its URDF "
        "velocity limit or moves further beyond its position range.")
    initial_joint_positions: tuple[float, ...] = _param(
        (0.0, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0), _A, "rad", "Joint positions at start and reset "
        "(A1, A2, E1, A3, A4, A5, A6); must lie inside the URDF ranges.",
        minimum=-math.pi, maximum=math.pi, length=N_JOINTS)
    scene_file: str = _param(
        "", _S, "", "Scene YAML (table, obstacles, phantom), e.g. config/scene.yaml; empty: "
        "the arm alone.")
    status_decimation: int = _param(
        10, _I, "cycles", "Publish the link status every this many cycles.",
        minimum=1, maximum=100000, read_only=False)
    clock_decimation: int = _param(
        10, _I, "cycles", "Publish /clock (the simulated time, for use_sim_time) every this "
        "many cycles; 0: not at all.", minimum=0, maximum=100000, read_only=False)
    tool_pose_decimation: int = _param(
        10, _I, "cycles", "Publish the ground-truth tool pose (lwr_tool in lwr_base_link) "
        "every this many cycles; 0: not at all.", minimum=0, maximum=100000, read_only=False)
    contacts_decimation: int = _param(
        10, _I, "cycles", "Publish the contact topics every this many cycles, each time the "
        "window's peak cycle (largest force on the phantom, else on the arm, else the latest), "
        "so no peak force or power is lost; 0: not at all.",
        minimum=0, maximum=100000, read_only=False)
    loop_record_file: str = _param(
        "", _S, "", "realtime: at shutdown, write every cycle's command latency and state "
        "period from the first answered cycle on (histograms, per-second maxima, link counters) "
        "as JSON to this file; empty: don't.")
    link: str = _param(
        "dds", _S, "", "The link to the remote side: dds (joint_states out, torque_command in, "
        "as ROS topics) or fri_udp (this node plays the KRC: FRI 1.0 datagrams over UDP to "
        "fri_remote_host:fri_remote_port, e.g. to lwr_fri; README).",
        allowed=("dds", "fri_udp"))
    fri_remote_host: str = _param(
        "127.0.0.1", _S, "", "fri_udp: host (name or IPv4 address) of the remote side that gets "
        "the measurement datagrams; commands from any other host are ignored and counted.")
    fri_remote_port: int = _param(
        49938, _I, "", "fri_udp: UDP port of the remote side (FRI's default 49938).",
        minimum=1, maximum=65535)
    fri_krc_host: str = _param(
        "0.0.0.0", _S, "", "fri_udp: local address the simulated KRC sends from and takes "
        "commands on; 0.0.0.0: every interface.")
    fri_krc_port: int = _param(
        0, _I, "", "fri_udp: local UDP port of the simulated KRC; 0: a free one.",
        minimum=0, maximum=65535)

    def __post_init__(self) -> None:
        SCHEMA.check(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> SimParameters:
        """Defaults overridden by ``values`` (e.g. a YAML dict); unknown names are errors."""
        return SCHEMA.from_mapping(values)


def _check_orders(p: SimParameters) -> None:
    """Cross-parameter checks: quality thresholds must be ordered PERFECT >= OK >= BAD."""
    for kind, (perfect, ok, bad), stricter in (
        ("answer_rate", (p.answer_rate_perfect, p.answer_rate_ok, p.answer_rate_bad), ">="),
        ("latency", (p.latency_perfect, p.latency_ok, p.latency_bad), "<="),
        ("jitter", (p.jitter_perfect, p.jitter_ok, p.jitter_bad), "<="),
    ):
        ordered = perfect >= ok >= bad if stricter == ">=" else perfect <= ok <= bad
        if not ordered:
            raise ParameterError(f"{kind}_ok", ok, f"need {kind}_perfect {stricter} {kind}_ok "
                                 f"{stricter} {kind}_bad, got {perfect}, {ok}, {bad}")


#: The schema: specs in declaration order, validation, README table.
SCHEMA: Schema[SimParameters] = Schema(SimParameters, _check_orders)
