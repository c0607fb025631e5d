"""Scenario files and the DDS runner: events land at exactly their cycle in lockstep, a run's
report (summary.json, plots, picture) comes from its bag, and the bag plays back on the arm's
timeline (one clock per run)."""

from __future__ import annotations

import dataclasses
import json
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from lwr_sim.sim_parameters import SimParameters
from saip_common.stamps import stamp_ns
from saip_experiments.analysis import read_bag
from saip_experiments.bags import Bag
from saip_experiments.demo import report
from saip_experiments.processes import installed_executable, wait_until
from saip_experiments.runner import RunResult, run_scenario
from saip_experiments.scenario import ScenarioError, load_scenario, scenario_from_dict
from saip_experiments.system import HarnessCallError, SystemClient
from saip_msgs.msg import SaipState
from support.e2e import ros_args
from support.rosproc import REPO_ROOT, ProcessGroup, isolate_this_process

SHORT = {
    "name": "short",
    "duration": 1.2,
    # lockstep_timeout: a state whose answer the simulator waited for in vain would add a
    # minute to the run (test_a_lockstep_run_waits_for_no_answer_in_vain)
    "sim": {"scene_file": str(REPO_ROOT / "config" / "scene.yaml"), "lockstep_timeout": 60.0},
    "controller": {"e_max": 2.0},
    "events": [
        {"t": 0.4, "label": "go", "pose": {"xyz": [0.45, -0.2, 0.45]}},
        {"t": 0.8, "label": "lower", "set": {"e_max": 0.5}},
    ],
    "render_at": ["1.0"],
}


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ({"duration": -1}, "duration"),
        ({"events": [{"t": 1.0}]}, "events[0]"),
        ({"events": [{"t": 1.0, "pose": {"xyz": [1, 2]}}]}, "events[0].pose.xyz"),
        ({"events": [{"t": 1.0, "pose": {}, "set": {}}]}, "events[0]"),
        ({"references": [{"kind": "joint_sine", "center": [0], "amplitude": [1, 2],
                          "start": 0, "stop": 1, "frequency": 1}]}, "references[0].amplitude"),
        ({"colour": "red"}, "<top>"),
        # the nodes' own schemas, at load time: a typo, a bad value, a missing file
        ({"controller": {"e_mx": 1.0}}, "controller.e_mx"),
        ({"controller": {"e_max": -1.0}}, "controller.e_max"),
        ({"controller": {"thread_priority": 100}}, "controller.thread_priority"),
        ({"controller": {"robot_description_file": "/no/such.urdf"}},
         "controller.robot_description_file"),
        ({"sim": {"physics_substeps": 0}}, "sim.physics_substeps"),
        ({"sim": {"scene_file": "/no/such/scene.yaml"}}, "sim.scene_file"),
        ({"events": [{"t": 1.0, "set": {"p_max": 0.0}}]}, "events[0].set.p_max"),
        ({"events": [{"t": 1.0, "set": {"link": "dds"}}]}, "events[0].set.link"),
    ],
)
def test_bad_scenarios_name_the_field(change: dict[str, object], where: str) -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({**SHORT, **change}, "test.yaml")
    assert info.value.where == where
    assert "test.yaml" in str(info.value)


def test_shipped_scenarios_load() -> None:
    files = [REPO_ROOT / "config" / "demo.yaml",
             *sorted((REPO_ROOT / "config" / "experiments").glob("*.yaml"))]
    for path in files:
        assert load_scenario(path).duration > 0


def test_a_scenario_files_relative_scene_is_checked_beside_it(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("duration: 1.0\nsim: {scene_file: scene.yaml}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.where == "sim.scene_file" and str(tmp_path / "scene.yaml") in str(info.value)
    (tmp_path / "scene.yaml").write_text((REPO_ROOT / "config" / "scene.yaml").read_text())
    assert load_scenario(path).sim["scene_file"] == str(tmp_path / "scene.yaml")


def test_a_simulator_that_exits_at_start_fails_the_run_with_its_reason(tmp_path: Path) -> None:
    """A value only the node refuses (the scenario's check bypassed): the run ends as soon as
    the simulator has exited, with its output, not after the service wait."""
    isolate_this_process()
    scenario = dataclasses.replace(scenario_from_dict(SHORT), sim={"physics_substeps": 0})
    with pytest.raises(HarnessCallError) as info:
        run_scenario(scenario, tmp_path / "run", "lockstep", on_progress=lambda _: None)
    assert "lwr_sim exited (2) before offering /lwr_sim/step" in str(info.value)
    assert "physics_substeps" in str(info.value)


def test_parameters_become_ros_args() -> None:
    s = scenario_from_dict({**SHORT, "controller": {"e_max": 2.0, "tank_mode": "hard",
                                                    "tank_energy_initial": [1.0, 2.5] * 3
                                                    + [0.5]}})
    assert s.ros_args("saip_controller") == [
        "--ros-args", "-p", "e_max:=2.0", "-p", "tank_mode:=hard",
        "-p", "tank_energy_initial:=[1.0, 2.5, 1.0, 2.5, 1.0, 2.5, 0.5]"]


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    """SHORT run once in lockstep (the tests below read it; none changes it)."""
    isolate_this_process()
    return run_scenario(scenario_from_dict(SHORT), tmp_path_factory.mktemp("lockstep") / "run",
                        "lockstep", on_progress=lambda _: None)


def test_a_lockstep_run_applies_events_at_their_cycle_and_reports_from_the_bag(
    lockstep_run: RunResult, tmp_path: Path,
) -> None:
    result, scenario = lockstep_run, lockstep_run.scenario
    assert result.event_cycles == [("go", 400), ("lower", 800)]
    state = read_bag(result.bag)["/saip_controller/state"]
    cycle = np.round(state.t * 1000).astype(int)
    e_max = dict(zip(cycle, state["e_max"], strict=True))
    assert (e_max[799], e_max[800]) == (2.0, 0.5)  # the change took effect at its cycle
    target_x = dict(zip(cycle, state["target_pose.position.x"], strict=True))
    assert target_x[399] != pytest.approx(0.45) and target_x[400] == pytest.approx(0.45)

    summary = report(result, scenario)
    assert json.loads((result.out_dir / "summary.json").read_text()) == summary
    # E_tot ≤ E_max in every cycle, unless the kinetic energy alone exceeds the lowered E_max:
    # then the spring is off (λ = 0, (3.24)) and the arm only slows down.
    over = state["energy_total"] - state["e_max"]
    assert np.all((over <= 1e-6) | (state["stiffness_scale"] == 0.0))
    assert summary["energy_total_peak_over_e_max_j"] == pytest.approx(over.max())
    for name in [*summary["files"]["plots"], *summary["files"]["pictures"]]:
        assert (result.out_dir / name).stat().st_size > 1000


def test_a_lockstep_run_waits_for_no_answer_in_vain(lockstep_run: RunResult) -> None:
    """State 0 goes out as the simulator starts, before the controller listens: the run's
    first step closes that cycle at once, not after lockstep_timeout; every later state is
    answered."""
    assert lockstep_run.wall_time_s < SHORT["sim"]["lockstep_timeout"]


def test_lockstep_readers_holds_state_1_until_that_many_readers_are_matched(
    tmp_path: Path,
) -> None:
    """A simulator paused at state 0 with lockstep_readers 2, stepped with one reader of
    joint_states matched: state 1 waits for a second one, then reaches both."""
    isolate_this_process()
    with ProcessGroup(tmp_path) as procs, SystemClient() as client:
        first = client.collect(JointState, "/joint_states")
        sim = procs.start("lwr_sim", [installed_executable("lwr_sim"), *ros_args(
            "clock_mode:=lockstep", "pause_at_cycle:=0", "lockstep_readers:=2",
            "lockstep_timeout:=0.05")])  # (state 0, if heard, is not waited for long)
        client.prepare(Trigger, "/lwr_sim/step", process=sim)
        client.wait_for_publisher("/joint_states", "lwr_sim", 60.0, sim)
        client.sim("pause", True)  # (it pauses by itself once state 0 is out: maybe not yet)
        client.sim("step")
        time.sleep(1.0)
        assert first.newest_stamp_ns() == 0, "state 1 went out to one reader of two"
        second = client.collect(JointState, "/joint_states")
        for reader in (first, second):
            wait_until(lambda r=reader: r.newest_stamp_ns() == 1_000_000, "state 1", 60.0)
        assert sim.running()


# A moving reference (one trajectory, sampled by the controller) that swings the tool into
# the phantom: contact about 0.27 s after its start (offline: 167 N peak 0.27 s in).
REPRODUCIBLE = {
    "name": "reproducible",
    "duration": 1.1,
    "sim": {"scene_file": str(REPO_ROOT / "config" / "scene.yaml")},
    "controller": {"e_max": 1.5, "p_max": 1.0, "feedforward_enabled": True},
    "events": [{"t": 0.4, "label": "phantom in the path", "phantom": {"xyz": [0.45, 0.14, 0.5]}}],
    "references": [{"kind": "joint_sine", "start": 0.5, "stop": 1.1, "frequency": 0.45,
                    "center": [0.0, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0],
                    "amplitude": [0.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}],
}
EXACT_TOPICS = ("/joint_states", "/torque_command", "/saip_controller/state")
WALL_CLOCK = "the bag's receive times (log_time) and ~/state.compute_time"


def recorded(bag: Path) -> dict[str, list[bytes]]:
    """The serialized messages of EXACT_TOPICS in the bag as recorded, in order, without the
    one wall-clock field of their contents: ~/state.compute_time, its last field, is cut off
    its last 8 bytes (not re-serialized: rclpy leaves CDR padding bytes undefined);
    receive times are not kept."""
    assert list(SaipState.get_fields_and_field_types())[-1] == "compute_time"
    out: dict[str, list[bytes]] = {topic: [] for topic in EXACT_TOPICS}
    for message in Bag(bag).messages(EXACT_TOPICS):
        data = message.data
        if message.topic == "/saip_controller/state":
            compute_time = deserialize_message(data, SaipState).compute_time
            assert struct.unpack("<d", data[-8:])[0] == compute_time  # what is cut
            data = data[:-8]
        out[message.topic].append(data)
    return out


def test_a_lockstep_run_with_a_moving_reference_and_contact_reproduces_bit_for_bit(
    tmp_path: Path,
) -> None:
    """The same scenario twice in lockstep: every joint state, torque command and ~/state
    identical byte for byte; excluded are the wall-clock fields only (`WALL_CLOCK`)."""
    isolate_this_process()
    scenario = scenario_from_dict(REPRODUCIBLE)
    runs = [run_scenario(scenario, tmp_path / f"run{i}", "lockstep", on_progress=lambda _: None)
            for i in range(2)]
    first, second = (recorded(r.bag) for r in runs)
    contact = read_bag(runs[0].bag)["/lwr_sim/phantom_wrench"]
    force = np.linalg.norm(np.stack([contact[f"wrench.force.{a}"] for a in "xyz"]), axis=0)
    assert force.max() > 20.0  # the arm did hit the phantom
    state = read_bag(runs[0].bag)["/saip_controller/state"]
    assert np.ptp(state["target_pose.position.y"][state.t > 0.5]) > 0.05  # the target moved
    for topic in EXACT_TOPICS:
        assert len(first[topic]) == len(second[topic]) > 800, topic
        differing = [i for i, (a, b) in enumerate(zip(first[topic], second[topic], strict=True))
                     if a != b]
        assert not differing, f"{topic}: {len(differing)} messages differ, first {differing[0]}"



CYCLE_NS = 1_000_000
# The recorder's clock is the last /clock it received, which lwr_sim publishes every 10th
# cycle (its default clock_decimation), just after that cycle's state: a message is recorded
# up to 10 cycles before its stamp; an answer can arrive after the next /clock. A few cycles
# beyond that either way is the arm's timeline; wall time is 1.8e9 s off.
CLOCK_DECIMATION = SimParameters().clock_decimation
RECORD_SLACK_NS = (CLOCK_DECIMATION + 5) * CYCLE_NS
# /diagnostics: stamped by the controller's clock, the /clock its executor last took, which
# may trail the recorder's by as long as that thread waited for the interpreter.
DIAGNOSTICS_LAG_NS = 500 * CYCLE_NS
# The recorder stamps a message when it takes it, as rosbag2 does: one that a stalled process
# delivered late is recorded late (one of 1200 by 53 ms in a loaded CI run). A clock error would
# shift them all, so each topic's 99th percentile is held to the slack, its worst to this.
WORST_LAG_NS = 500 * CYCLE_NS


def test_a_lockstep_bag_plays_back_on_the_arms_timeline(lockstep_run: RunResult) -> None:
    """Every stamped message sits where its stamp says on the bag's timeline; /diagnostics is
    stamped on the same clock; the metadata names the distribution."""
    offsets: dict[str, list[int]] = {}
    stamps: dict[str, list[int]] = {}
    with Reader(lockstep_run.bag) as bag:
        assert bag.ros_distro == "jazzy"
    reader = Bag(lockstep_run.bag)
    record_times = []
    for message in reader.messages():  # playback order: by record timestamp
        record_ns = message.log_time_ns
        assert not record_times or record_ns >= record_times[-1]
        record_times.append(record_ns)
        header = getattr(reader.decode(message), "header", None)
        if header is None:
            continue
        stamp = stamp_ns(header.stamp)
        offsets.setdefault(message.topic, []).append(record_ns - stamp)
        stamps.setdefault(message.topic, []).append(stamp)
    bag_start, bag_end = record_times[0], record_times[-1]
    assert {"/joint_states", "/torque_command", "/saip_controller/state",
            "/lwr_sim/link_status", "/diagnostics"} <= offsets.keys()
    for topic, topic_offsets in offsets.items():
        lags = np.array(topic_offsets)
        assert lags.min() >= -RECORD_SLACK_NS, (topic, lags.min())
        if topic == "/diagnostics":
            assert lags.max() <= DIAGNOSTICS_LAG_NS, (topic, lags.max())
        else:
            assert np.percentile(lags, 99) <= RECORD_SLACK_NS, (topic, np.percentile(lags, 99))
            assert lags.max() <= WORST_LAG_NS, (topic, lags.max())
        # played back in record order, each topic's stamps never go back
        assert np.all(np.diff(stamps[topic]) >= 0), topic
    # the timeline spans the simulated run: from its first cycle to its last
    states = np.array(stamps["/joint_states"])
    assert abs(bag_start - states.min()) <= RECORD_SLACK_NS
    assert abs(bag_end - states.max()) <= RECORD_SLACK_NS
    assert states.max() >= SHORT["duration"] * 1e9 - RECORD_SLACK_NS
