"""Run a scenario offline: the same core and world as the nodes, in one process, no middleware.

``SaipController`` (the controller node's core) and ``World`` + ``FriLink`` (the simulator
node's) are driven in the order the two nodes follow in lockstep, so an offline run gives the
torques of a DDS lockstep run (`saip_experiments.runner`) to numerical precision, many times faster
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

The returned series have the bag's topics and field names (`saip_experiments.analysis.read_bag`), so
summaries, checks and plots read an offline run like a recorded one.

Differences from a DDS run, all at the edges: (a) the controller process answers its first
state some cycles after the simulator started (``first_answer_cycle``, from the bag; before
it the link is unanswered and the arm on its brakes). Everything else, setpoints and
references included (one trajectory each, sampled by the same `TargetFollower` at each
state's stamp), happens at the same cycle in both.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from geometry_msgs.msg import Pose as PoseMsg
from trajectory_msgs.msg import JointTrajectory

from lwr_description import urdf_path
from lwr_sim.fri import reported
from lwr_sim.scene import Pose
from lwr_sim.sim_cycle import SimCycle
from lwr_sim.world import StepResult
from saip_common.joint_order import JointOrder
from saip_common.stamps import NS_PER_S
from saip_controller.core import RobotModel, SaipOutput, SaipParameters, SaipTarget, apply_changes
from saip_controller.core.state_cycle import StateCycle
from saip_controller.messages import (
    homogeneous_to_pose,
    joint_trajectory_plan,
    pose_to_homogeneous,
    pose_values,
)
from saip_experiments.analysis import Series
from saip_experiments.picture import world_of
from saip_experiments.runner import PERIOD_S, joints_trajectory, reference_trajectory
from saip_experiments.scenario import Event, Scenario

ROWS_PER_PASS = 1000  # cycles recorded at once (`run_offline`)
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

    def put_columns(self, ks: np.ndarray, t: np.ndarray, columns: dict[str, Any]) -> None:
        """Rows ``ks`` at times ``t`` at once: one column (a row per k) for each field."""
        self.t[ks] = t
        for name, column in columns.items():
            values = np.asarray(column, dtype=float)
            full = self.fields.get(name)
            if full is None:
                full = np.full((self.n, *values.shape[1:]), np.nan)
                self.fields[name] = full
            full[ks] = values
        self.rows = max(self.rows, int(ks[-1]) + 1)

    def series(self) -> Series:
        keep = np.isfinite(self.t[: self.rows])
        return Series(self.t[: self.rows][keep],
                      {k: v[: self.rows][keep] for k, v in self.fields.items()})


_POSE_FIELDS = ("position.x", "position.y", "position.z", "orientation.x", "orientation.y",
                "orientation.z", "orientation.w")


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


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off during a run, as it was before after it.

    Why: a run makes no cyclic garbage (``gc.collect()`` after a run with the collector off
    finds none; tested), but its rows, kept for a pass, survive into the oldest generation and
    set off full collections, each a walk over every object of the process: 70-100 ms, 6-8 %
    of the demo's run, in some runs (``gc.callbacks``). The nodes pace theirs (`GcPacer`)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


@_collector_paused()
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
    # Rows are kept per cycle and become columns every ROWS_PER_PASS cycles: put per cycle and
    # field was a fifth of a run's time; kept whole, a long run's rows would fill the memory.
    world_rows: list[tuple[int, float, StepResult]] = []
    controller_rows: list[tuple[int, float, SaipOutput, np.ndarray]] = []
    status_every = world.params.status_decimation
    result = world.reset()
    sim = SimCycle(world, world.params, result)
    link = sim.link
    for k in range(n_cycles):
        if len(world_rows) >= ROWS_PER_PASS:
            _record(tables, world_rows, controller_rows)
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
        world_rows.append((k, t, result))
        if k % status_every == 0:
            s = link.status()
            tables["/lwr_sim/link_status"].put(k, t, {
                "mode": int(s.mode), "quality": int(s.quality),
                "latency_p50": reported(s.latency_p50), "latency_p99": reported(s.latency_p99),
                "latency_max": reported(s.latency_max), "total_misses": s.total_misses})
        applied += [(item.label or item.kind, k) for kind, item in items
                    if kind == "event" and k > 0]
        if k < first_answer_cycle:
            continue
        ctl.deliver(items)
        out, target = ctl.on_state(result.q, result.qd, stamp[0] * NS_PER_S + stamp[1], t)
        link.on_command(stamp, out.tau_applied, t)
        controller_rows.append((k, t, out, target.H_d0))
    _record(tables, world_rows, controller_rows)
    on_progress(f"[{scenario.name}] offline: {scenario.duration:g} s simulated in "
                f"{time.monotonic() - started:.1f} s")
    series = {name: table.series() for name, table in tables.items() if table.rows}
    return OfflineRun(scenario=scenario, series=series, wall_time_s=time.monotonic() - started,
                      event_cycles=applied)


def _record(tables: dict[str, _Table], world_rows: list[tuple[int, float, StepResult]],
            controller_rows: list[tuple[int, float, SaipOutput, np.ndarray]]) -> None:
    """Move the rows kept so far into the tables."""
    if world_rows:
        _record_world(tables, world_rows)
        world_rows.clear()
    if controller_rows:
        _record_controller(tables, controller_rows)
        controller_rows.clear()


def _axes(prefix: str, values: np.ndarray, axes: str = _AXES) -> dict[str, np.ndarray]:
    """Columns ``prefix.x`` ... of rows of vectors, as the bag flattens a vector message."""
    return {f"{prefix}.{a}": values[:, i] for i, a in enumerate(axes)}


def _record_world(tables: dict[str, _Table], rows: list[tuple[int, float, StepResult]]
                  ) -> None:
    ks_, t_, results = zip(*rows, strict=True)
    ks, t = np.array(ks_), np.array(t_)
    by_field = dict(zip(StepResult._fields, zip(*results, strict=True), strict=True))

    def column(name: str) -> np.ndarray:
        return np.array(by_field[name], dtype=float)

    tables["/joint_states"].put_columns(ks, t, {
        "position": column("q"), "velocity": column("qd"), "effort": column("tau_msr")})
    tables["/lwr_sim/tool_pose"].put_columns(ks, t, {
        **_axes("pose.position", column("tool_position")),
        **_axes("pose.orientation", column("tool_quat_wxyz"), "wxyz")})
    link_sum = column("link_wrenches").sum(axis=1)  # over the links, as the node sums them
    for topic, wrench in (("/lwr_sim/contact_wrench", link_sum),
                          ("/lwr_sim/phantom_wrench", column("phantom_wrench"))):
        tables[topic].put_columns(ks, t, {**_axes("wrench.force", wrench[:, :3]),
                                          **_axes("wrench.torque", wrench[:, 3:])})
    tables["/lwr_sim/contact_status"].put_columns(ks, t, {
        "robot_contacts": column("robot_contacts"), "phantom_power": column("phantom_power"),
        "phantom_energy": column("phantom_energy"),
        **_axes("phantom_displacement", column("phantom_displacement"))})


def _record_controller(tables: dict[str, _Table],
                       rows: list[tuple[int, float, SaipOutput, np.ndarray]]) -> None:
    ks_, t_, outs, targets = zip(*rows, strict=True)
    ks, t = np.array(ks_), np.array(t_)
    by_field = dict(zip(SaipOutput._fields, zip(*outs, strict=True), strict=True))

    def column(name: str) -> np.ndarray:
        return np.array(by_field[name], dtype=float)

    def pose(prefix: str, poses: tuple[np.ndarray, ...]) -> dict[str, np.ndarray]:
        per_cycle: list[tuple[float, ...]] = []
        last: np.ndarray | None = None
        for H in poses:  # the node's own conversion, once for a pose held over cycles
            if H is not last:
                last, values = H, pose_values(H)
            per_cycle.append(values)
        table = np.array(per_cycle)
        return {f"{prefix}.{name}": table[:, i] for i, name in enumerate(_POSE_FIELDS)}

    tau_applied = column("tau_applied")
    tables["/torque_command"].put_columns(ks, t, {"effort": tau_applied})
    fields = ("e_max", "p_max", "energy_kinetic", "energy_potential",
              "energy_potential_initial", "energy_total", "stiffness_scale",
              "feedforward_scale", "damping_scale", "power_scale", "power_manipulator",
              "power_manipulator_desired", "power_gravity", "tank_energy", "tank_depleted",
              "tau_desired", "tau_tank", "tau_gravity", "torque_saturated")
    tables["/saip_controller/state"].put_columns(ks, t, {
        **{name: column(name) for name in fields}, "tau_applied": tau_applied,
        "position_error": column("error_translational"),
        "orientation_error": column("error_rotational"), "compute_time": np.zeros(len(rows)),
        **pose("tool_pose", by_field["tool_pose"]), **pose("target_pose", targets)})
