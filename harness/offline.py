"""Run a scenario offline: the same core and world as the nodes, in one process, no middleware.

``SaipController`` (the controller node's core) and ``World`` + ``FriLink`` (the simulator
node's) are driven in the order the two nodes follow in lockstep, so an offline run gives the
torques of a DDS lockstep run (`harness.runner`) to numerical precision, many times faster
than real time; the sweeps of the experiments use it. Per cycle k ≥ 1:

1. the events of cycle k that act on the world (push, phantom move) are applied: the DDS
   runner applies them while the simulator is paused after publishing state k − 1;
2. simulator, in the node's own per-cycle order (`SimCycle`): ``FriLink.tick`` closes cycle
   k − 1 (the answer to state k − 1 counts, else the held command or the brakes), the world
   advances one cycle, state k is "published" (``FriLink.state_sent``);
3. controller, on state k, by the node's own per-state rules (`StateCycle`): a parameter
   change takes effect at this cycle boundary; the first state holds the pose found then;
   setpoints of cycle k (pose, joints, reference samples) are in; ``SaipController.step``;
   its command answers state k (``FriLink.on_command``).

The returned series have the bag's topics and field names (`harness.analysis.read_bag`), so
summaries, checks and plots read an offline run like a recorded one.

Differences from a DDS run, all at the edges: (a) the controller process answers its first
state some cycles after the simulator started (``first_answer_cycle``, from the bag; before
it the link is unanswered and the arm on its brakes). Everything else, setpoints and
references included (one trajectory each, sampled by the same `TargetFollower` at each
state's stamp), happens at the same cycle in both.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from geometry_msgs.msg import Pose as PoseMsg
from trajectory_msgs.msg import JointTrajectory

from harness.analysis import Series
from harness.picture import world_of
from harness.runner import PERIOD_S, joints_trajectory, reference_trajectory
from harness.scenario import Event, Scenario
from lwr_description import urdf_path
from lwr_sim.scene import Pose
from lwr_sim.sim_cycle import SimCycle
from saip_controller.core import RobotModel, SaipOutput, SaipParameters, SaipTarget, apply_changes
from saip_controller.core.state_cycle import StateCycle
from saip_controller.messages import (
    JointOrder,
    homogeneous_to_pose,
    joint_trajectory_plan,
    pose_to_homogeneous,
    pose_values,
)

NS = 1_000_000_000
_AXES = "xyz"


@dataclass
class OfflineRun:
    """An offline run: bag-like series, when each event took effect, how long it took."""

    scenario: Scenario
    series: dict[str, Series]
    wall_time_s: float
    event_cycles: list[tuple[str, int]] = field(default_factory=list)


class _Table:
    """Per-cycle rows of one topic, preallocated; becomes a `Series`."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.t = np.full(n, np.nan)
        self.fields: dict[str, np.ndarray] = {}
        self.rows = 0

    def put(self, k: int, t: float, values: dict[str, Any]) -> None:
        self.t[k] = t
        for name, value in values.items():
            column = self.fields.get(name)
            if column is None:
                column = np.full((self.n, *np.shape(value)), np.nan)
                self.fields[name] = column
            column[k] = value
        self.rows = max(self.rows, k + 1)

    def series(self) -> Series:
        keep = np.isfinite(self.t[: self.rows])
        return Series(self.t[: self.rows][keep],
                      {k: v[: self.rows][keep] for k, v in self.fields.items()})


_POSE_FIELDS = ("position.x", "position.y", "position.z", "orientation.x", "orientation.y",
                "orientation.z", "orientation.w")


def _pose_fields(prefix: str, H: np.ndarray) -> dict[str, float]:
    """A pose as the bag flattens it (``prefix.position.x`` ... ``prefix.orientation.w``), by
    the node's own conversion (`pose_values`), without a message object per cycle."""
    return {f"{prefix}.{name}": v for name, v in zip(_POSE_FIELDS, pose_values(H), strict=True)}


def _setpoint_pose(xyz: list[float], quat_xyzw: tuple[float, ...]) -> np.ndarray:
    """H_d0 of a pose event, through the message fields as the node receives it."""
    msg = PoseMsg()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in xyz)
    o = msg.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quat_xyzw)
    return pose_to_homogeneous(msg)


class _Controller:
    """The controller node in lockstep without I/O: setpoints go through the node's own
    message checks, states through its per-state rules (`StateCycle`)."""

    def __init__(self, scenario: Scenario) -> None:
        self.model = RobotModel(urdf_path())
        self.parameters = apply_changes(SaipParameters(), dict(scenario.controller))
        self.cycle = StateCycle(self.model, self.parameters)
        self.order = JointOrder(self.model.joint_names)
        self.last: SaipOutput | None = None

    def set(self, changes: dict[str, Any]) -> None:
        """A parameter change through the parameter service: validated now, applied at the
        next state."""
        self.parameters = apply_changes(self.parameters, changes)

    def pose(self, event: Event) -> None:
        quat = event.data.get("quat_xyzw")
        if quat is None:  # the runner takes the orientation of the last ~/state
            if self.last is None:
                raise RuntimeError(f"pose event at {event.t} s before the controller's first "
                                   "state: nothing to keep the orientation of")
            pose = PoseMsg()
            homogeneous_to_pose(self.last.tool_pose, pose)
            o = pose.orientation
            quat = (o.x, o.y, o.z, o.w)
        self.cycle.submit(SaipTarget(_setpoint_pose(event.data["xyz"], quat)))

    def joints(self, msg: JointTrajectory) -> None:
        self.cycle.submit(joint_trajectory_plan(msg, self.order, self.model.limits))

    def deliver(self, items: list[tuple[str, Any]]) -> None:
        """The setpoints, references and parameter changes of this cycle arrive."""
        for kind, item in items:
            if kind == "reference":
                self.joints(reference_trajectory(item))
            elif item.kind == "pose":
                self.pose(item)
            elif item.kind == "joints":
                self.joints(joints_trajectory(item))
            elif item.kind == "set":
                self.set(dict(item.data))

    def on_state(self, q: np.ndarray, qd: np.ndarray, t_ns: int, t: float
                 ) -> tuple[SaipOutput, SaipTarget]:
        """State of stamp ``t_ns`` [ns] at simulated time ``t`` [s], as the node steps it."""
        p = self.parameters
        result = self.cycle.step(self.cycle.session(t_ns, t, p.state_timeout), t_ns, t, q, qd,
                                 p)
        self.last = result.output
        return result.output, result.target


def _timeline(scenario: Scenario, cycle_s: float) -> dict[int, list[tuple[str, Any]]]:
    """What happens at each cycle: events, and each reference (one trajectory) at its start."""
    at: dict[int, list[tuple[str, Any]]] = {}
    for event in scenario.events:
        at.setdefault(round(event.t / cycle_s), []).append(("event", event))
    for ref in scenario.references:
        at.setdefault(round(ref.start / cycle_s), []).append(("reference", ref))
    return at


def run_offline(scenario: Scenario, first_answer_cycle: int = 0,
                on_progress: Callable[[str], None] = print) -> OfflineRun:
    """Run one scenario offline (module docstring); the series start at cycle 0."""
    started = time.monotonic()
    world = world_of(scenario)
    cycle_s = world.cycle_time
    if abs(cycle_s - PERIOD_S) > 1e-12:
        raise ValueError(f"{scenario.source}: cycle_time {cycle_s} s; events are in 1 ms "
                         "cycles like the DDS runner's")
    ctl = _Controller(scenario)
    if tuple(ctl.model.joint_names) != tuple(world.joint_names):
        raise ValueError(f"controller joints {ctl.model.joint_names} are not the world's "
                         f"{world.joint_names}")
    n_cycles = round(scenario.duration / cycle_s) + 1
    tables = {name: _Table(n_cycles) for name in (
        "/joint_states", "/torque_command", "/saip_controller/state", "/lwr_sim/tool_pose",
        "/lwr_sim/contact_wrench", "/lwr_sim/phantom_wrench", "/lwr_sim/contact_status",
        "/lwr_sim/link_status")}
    timeline = _timeline(scenario, cycle_s)
    applied: list[tuple[str, int]] = []
    status_every = world.params.status_decimation
    result = world.reset()
    sim = SimCycle(world, world.params, result)
    link = sim.link
    for k in range(n_cycles):
        t = k * cycle_s
        items = timeline.get(k, [])
        if k > 0:
            for kind, item in items:  # the world changes while the simulator is paused
                if kind == "event" and item.kind == "push":
                    world.apply_push(item.data["link"], [*item.data["force"], 0.0, 0.0, 0.0],
                                     item.data["duration"])
                elif kind == "event" and item.kind == "phantom":
                    world.set_phantom_pose(Pose(xyz=tuple(item.data["xyz"])))
            sim.close((k - 1) * cycle_s)
            result = world.observe()
        stamp = sim.state_sent(t)
        _record_world(tables, k, t, result)
        if k % status_every == 0:
            s = link.status()
            tables["/lwr_sim/link_status"].put(k, t, {
                "mode": int(s.mode), "quality": int(s.quality),
                "latency_p50": _finite(s.latency_p50), "latency_p99": _finite(s.latency_p99),
                "latency_max": _finite(s.latency_max), "total_misses": s.total_misses})
        applied += [(item.label or item.kind, k) for kind, item in items
                    if kind == "event" and k > 0]
        if k < first_answer_cycle:
            continue
        ctl.deliver(items)
        out, target = ctl.on_state(result.q, result.qd, stamp[0] * NS + stamp[1], t)
        link.on_command(stamp, out.tau_applied, t)
        _record_controller(tables, k, t, out, target)
    on_progress(f"[{scenario.name}] offline: {scenario.duration:g} s simulated in "
                f"{time.monotonic() - started:.1f} s")
    series = {name: table.series() for name, table in tables.items() if table.rows}
    return OfflineRun(scenario, series, time.monotonic() - started, applied)


def _finite(value: float) -> float:
    return value if np.isfinite(value) else 0.0


def _record_world(tables: dict[str, _Table], k: int, t: float, r: Any) -> None:
    tables["/joint_states"].put(k, t, {"position": r.q, "velocity": r.qd,
                                       "effort": r.tau_msr})
    pose = {f"pose.position.{a}": float(v) for a, v in zip(_AXES, r.tool_position, strict=True)}
    pose.update({f"pose.orientation.{a}": float(v)
                 for a, v in zip("wxyz", r.tool_quat_wxyz, strict=True)})
    tables["/lwr_sim/tool_pose"].put(k, t, pose)
    for topic, wrench in (("/lwr_sim/contact_wrench", np.sum(r.link_wrenches, axis=0)),
                          ("/lwr_sim/phantom_wrench", r.phantom_wrench)):
        tables[topic].put(k, t, {
            **{f"wrench.force.{a}": float(v) for a, v in zip(_AXES, wrench[:3], strict=True)},
            **{f"wrench.torque.{a}": float(v) for a, v in zip(_AXES, wrench[3:], strict=True)}})
    tables["/lwr_sim/contact_status"].put(k, t, {
        "robot_contacts": r.robot_contacts, "phantom_power": r.phantom_power,
        "phantom_energy": r.phantom_energy,
        **{f"phantom_displacement.{a}": float(v)
           for a, v in zip(_AXES, r.phantom_displacement, strict=True)}})


def _record_controller(tables: dict[str, _Table], k: int, t: float, out: SaipOutput,
                       target: SaipTarget) -> None:
    tables["/torque_command"].put(k, t, {"effort": out.tau_applied})
    tables["/saip_controller/state"].put(k, t, {
        "e_max": out.e_max, "p_max": out.p_max, "energy_kinetic": out.energy_kinetic,
        "energy_potential": out.energy_potential,
        "energy_potential_initial": out.energy_potential_initial,
        "energy_total": out.energy_total, "stiffness_scale": out.stiffness_scale,
        "feedforward_scale": out.feedforward_scale,
        "damping_scale": out.damping_scale, "power_scale": out.power_scale,
        "power_manipulator": out.power_manipulator,
        "power_manipulator_desired": out.power_manipulator_desired,
        "power_gravity": out.power_gravity, "tank_energy": out.tank_energy,
        "tank_depleted": out.tank_depleted, "tau_desired": out.tau_desired,
        "tau_tank": out.tau_tank, "tau_applied": out.tau_applied,
        "tau_gravity": out.tau_gravity, "torque_saturated": out.torque_saturated,
        "position_error": out.error_translational,
        "orientation_error": out.error_rotational, "compute_time": 0.0,
        **_pose_fields("tool_pose", out.tool_pose), **_pose_fields("target_pose", target.H_d0)})
