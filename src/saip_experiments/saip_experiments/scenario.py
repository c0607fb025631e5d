"""Scenario files: what a run sets up and what happens when, in simulated time.

A scenario (YAML, ``config/demo.yaml``, ``config/experiments/*.yaml``) names the simulator's
and the controller's parameters (checked when it is loaded against the schemas the nodes bind,
`NODE_SCHEMAS`), a duration, and
timed events: pose setpoints, joint references, parameter changes, pushes, phantom moves,
and periodic references (each sent as one trajectory at its start). The DDS runner
(`saip_experiments.runner`) and the offline runner drive the same file, so one scenario is one
experiment however it runs.

Times are simulated seconds since the simulator started (the ``joint_states`` stamps); the
FRI link enters command mode about 0.1 s in, so events start later than that.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lwr_fri.parameters import ENDPOINT_SCHEMA
from lwr_sim.scene import SceneError, load_scene
from lwr_sim.sim_parameters import SCHEMA as SIM_SCHEMA
from saip_bringup.demo_set import RECORDED_TOPICS as DEFAULT_TOPICS
from saip_bringup.demo_set import resolve_files
from saip_common.realtime import SCHEMA as REALTIME_SCHEMA
from saip_common.schema import ParameterError, Schema
from saip_common.values import BadValueError, finite_number, number_items
from saip_controller.core import SCHEMA as CONTROLLER_SCHEMA
from saip_controller.diagnostics import REPORT_SCHEMA
from saip_controller.link import LINK_SCHEMA

EVENT_KINDS = ("pose", "joints", "set", "push", "phantom")
# The parameter sets each node binds (lwr_sim.sim_node; saip_controller.controller_node, its
# FRI endpoint with link fri_udp; both nodes' real-time settings, saip_common.hot_loop), by the
# scenario section that sets them, and what rclpy declares itself. A node ignores a name it
# does not declare and exits on a bad value; a scenario is checked against the same schemas
# when it is loaded, so that a typo or a bad value is refused then, by its field, and not
# found minutes into a run (or never).
NODE_SCHEMAS: dict[str, tuple[Schema[Any], ...]] = {
    "sim": (SIM_SCHEMA, REALTIME_SCHEMA),
    "controller": (CONTROLLER_SCHEMA, LINK_SCHEMA, ENDPOINT_SCHEMA, REPORT_SCHEMA,
                   REALTIME_SCHEMA),
}
RCLPY_PARAMETERS = ("use_sim_time",)
REFERENCE_KINDS = ("joint_sine",)


class ScenarioError(ValueError):
    """A scenario file that cannot be run; names the file, the field and why."""

    def __init__(self, source: str, where: str, reason: str) -> None:
        super().__init__(f"{source}: {where}: {reason}")
        self.where = where
        self.reason = reason


@dataclass(frozen=True)
class Event:
    """One thing that happens at simulated time ``t`` [s].

    ``pose``: {xyz [m], quat_xyzw (default: keep the tool's orientation at that time)};
    ``joints``: {positions [rad], velocities [rad/s], accelerations [rad/s^2]};
    ``set``: {controller parameter: value}; ``push``: {link, force [N], duration [s]};
    ``phantom``: {xyz [m]}.
    """

    t: float
    kind: str
    data: Mapping[str, Any]
    label: str = ""


@dataclass(frozen=True)
class Reference:
    """A joint reference from ``start`` to ``stop`` [s] (periodic motion), sent as one
    trajectory at ``start`` (`saip_experiments.runner.reference_trajectory`).

    ``joint_sine``: r_i(t) = center_i + amplitude_i sin(2π f (t − start)), with its exact
    derivatives (feedforward), a point every ``period`` [s] (the controller interpolates
    quintically between them).
    """

    kind: str
    start: float
    stop: float
    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    frequency: float
    period: float = 0.01

    def at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """r, ṙ, r̈ at time t [s]."""
        w = 2.0 * math.pi * self.frequency
        phase = w * (t - self.start)
        s, c = math.sin(phase), math.cos(phase)
        r = [c0 + a * s for c0, a in zip(self.center, self.amplitude, strict=True)]
        rd = [a * w * c for a in self.amplitude]
        rdd = [-a * w * w * s for a in self.amplitude]
        return r, rd, rdd


@dataclass(frozen=True)
class Scenario:
    """A run: parameters of both nodes, duration [s], events and references, what to record."""

    name: str
    description: str
    duration: float
    sim: Mapping[str, Any] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    events: tuple[Event, ...] = ()
    references: tuple[Reference, ...] = ()
    record: tuple[str, ...] = DEFAULT_TOPICS
    render_at: tuple[str, ...] = ()  # instants for pictures: "peak_contact" or a time "3.5"
    source: str = "<dict>"

    def ros_args(self, node: str) -> list[str]:
        """``--ros-args -p name:=value ...`` for one node (YAML values, as ros2 run takes)."""
        params = self.sim if node == "lwr_sim" else self.controller
        args = ["--ros-args"]
        for name, value in params.items():
            text = yaml.safe_dump(value, default_flow_style=True).removesuffix("...\n").strip()
            args += ["-p", f"{name}:={text}"]
        return args


def _number(source: str, where: str, value: object, positive: bool = False) -> float:
    try:
        return finite_number(value, positive=positive)
    except BadValueError as problem:
        raise ScenarioError(source, where, f"{value!r}: {problem}") from None


def _vector(source: str, where: str, value: object, n: int | None = None) -> tuple[float, ...]:
    try:
        items = number_items(value, n)
    except BadValueError as problem:
        raise ScenarioError(source, where, f"{value!r}: {problem}") from None
    return tuple(_number(source, f"{where}[{i}]", v) for i, v in enumerate(items))


def _event(source: str, i: int, raw: object) -> Event:
    where = f"events[{i}]"
    if not isinstance(raw, Mapping) or "t" not in raw:
        raise ScenarioError(source, where, "must be a mapping with 't' and one event kind")
    kinds = [k for k in raw if k in EVENT_KINDS]
    unknown = set(raw) - {"t", "label", *EVENT_KINDS}
    if len(kinds) != 1 or unknown:
        raise ScenarioError(source, where, f"needs exactly one of {EVENT_KINDS}, got {list(raw)}")
    kind = kinds[0]
    data = raw[kind]
    if not isinstance(data, Mapping):
        raise ScenarioError(source, f"{where}.{kind}", "must be a mapping")
    if kind in ("pose", "phantom"):
        _vector(source, f"{where}.{kind}.xyz", data.get("xyz"), 3)
    if kind == "pose" and "quat_xyzw" in data:
        _vector(source, f"{where}.pose.quat_xyzw", data["quat_xyzw"], 4)
    if kind == "joints":
        _vector(source, f"{where}.joints.positions", data.get("positions"))
    if kind == "push":
        _vector(source, f"{where}.push.force", data.get("force"), 3)
        _number(source, f"{where}.push.duration", data.get("duration"), positive=True)
    return Event(_number(source, f"{where}.t", raw["t"]), kind, dict(data),
                 str(raw.get("label", "")))


def _reference(source: str, i: int, raw: object) -> Reference:
    where = f"references[{i}]"
    if not isinstance(raw, Mapping) or raw.get("kind") not in REFERENCE_KINDS:
        raise ScenarioError(source, where, f"needs kind in {REFERENCE_KINDS}")
    center = _vector(source, f"{where}.center", raw.get("center"))
    amplitude = _vector(source, f"{where}.amplitude", raw.get("amplitude"), len(center))
    return Reference(
        kind=raw["kind"], start=_number(source, f"{where}.start", raw.get("start")),
        stop=_number(source, f"{where}.stop", raw.get("stop")), center=center,
        amplitude=amplitude,
        frequency=_number(source, f"{where}.frequency", raw.get("frequency"), positive=True),
        period=_number(source, f"{where}.period", raw.get("period", 0.01), positive=True),
    )


def _node_parameters(source: str, section: str, values: Mapping[str, Any]) -> None:
    """Each parameter of a section is one its node declares, and valid in its set (per
    parameter, then the set's own rule, on the defaults of the rest)."""
    schemas = NODE_SCHEMAS[section]
    by_schema: dict[int, dict[str, Any]] = {}
    for name, value in values.items():
        owner = next((i for i, schema in enumerate(schemas)
                      if any(spec.name == name for spec in schema.specs)), None)
        if owner is None:
            if name in RCLPY_PARAMETERS:
                continue
            raise ScenarioError(source, f"{section}.{name}",
                                f"not a parameter of the {section} node")
        by_schema.setdefault(owner, {})[name] = value
    for owner, subset in by_schema.items():
        try:
            schemas[owner].from_mapping(subset)
        except ParameterError as problem:
            raise ScenarioError(source, f"{section}.{problem.name}", problem.reason) from None


def _parameter_changes(source: str, controller: Mapping[str, Any],
                       events: list[tuple[int, Event]]) -> None:
    """The ``set`` events, in time order from the scenario's own controller parameters, as the
    parameter service takes them (as ``ros2 param set`` would): each a change of the SAIP
    set that may change at run time, valid with the changes before it."""
    names = {spec.name for spec in CONTROLLER_SCHEMA.specs}
    applied = CONTROLLER_SCHEMA.from_mapping({k: v for k, v in controller.items() if k in names})
    for i, event in events:
        if event.kind != "set":
            continue
        where = f"events[{i}].set"
        for name in event.data:
            if name not in names:
                raise ScenarioError(source, f"{where}.{name}",
                                    "not a run-time parameter of the controller")
        try:
            applied = CONTROLLER_SCHEMA.with_changes(applied, event.data)
        except ParameterError as problem:
            raise ScenarioError(source, f"{where}.{problem.name}", problem.reason) from None


def _input_files(source: str, scenario: Scenario) -> None:
    """The files the nodes read at start-up exist, and the scene is a valid one."""
    scene = scenario.sim.get("scene_file")
    if scene:
        try:
            load_scene(scene)
        except SceneError as problem:
            raise ScenarioError(source, "sim.scene_file", str(problem)) from None
    urdf = scenario.controller.get("robot_description_file")
    if urdf and not Path(urdf).is_file():
        raise ScenarioError(source, "controller.robot_description_file", f"{urdf}: no such file")


def scenario_from_dict(raw: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a scenario mapping (the YAML layout) into a `Scenario`; its file parameters
    name files as the nodes will open them (relative: to the working directory)."""
    scenario = _scenario(raw, source)
    _input_files(source, scenario)
    return scenario


def _scenario(raw: Mapping[str, Any], source: str) -> Scenario:
    allowed = {"name", "description", "duration", "sim", "controller", "events", "references",
               "record", "render_at"}
    if not isinstance(raw, Mapping) or set(raw) - allowed:
        extra = sorted(set(raw) - allowed) if isinstance(raw, Mapping) else raw
        raise ScenarioError(source, "<top>", f"unknown keys {extra}; allowed: {sorted(allowed)}")
    for key in ("sim", "controller"):
        if not isinstance(raw.get(key) or {}, Mapping):
            raise ScenarioError(source, key, "must be a mapping of parameter: value")
        _node_parameters(source, key, raw.get(key) or {})
    timed = sorted(((i, _event(source, i, e)) for i, e in enumerate(raw.get("events") or [])),
                   key=lambda item: item[1].t)
    _parameter_changes(source, raw.get("controller") or {}, timed)
    events = tuple(event for _, event in timed)
    references = tuple(_reference(source, i, r) for i, r in enumerate(raw.get("references")
                                                                        or []))
    return Scenario(
        name=str(raw.get("name") or Path(source).stem),
        description=str(raw.get("description", "")),
        duration=_number(source, "duration", raw.get("duration"), positive=True),
        sim=dict(raw.get("sim") or {}), controller=dict(raw.get("controller") or {}),
        events=events, references=references,
        record=tuple(raw.get("record") or DEFAULT_TOPICS),
        render_at=tuple(str(x) for x in raw.get("render_at") or ()),
        source=source,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; its relative ``*_file`` parameters are relative
    to it (`saip_bringup.demo_set.resolve_files`)."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(str(path), "<file>", f"cannot be read as YAML: {exc}") from exc
    scenario = _scenario(raw or {}, str(path))
    scenario = dataclasses.replace(scenario, sim=resolve_files(scenario.sim, path),
                                   controller=resolve_files(scenario.controller, path))
    _input_files(str(path), scenario)
    return scenario
