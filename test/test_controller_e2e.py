"""The two nodes over DDS in lockstep: the SAIP guarantees as a user sees them on the wire.

Each test starts ``lwr_sim`` (lockstep, so runs do not depend on the machine's load) and
``saip_controller`` as separate processes from install/, drives them through topics and the
standard parameter services only, and checks what ``~/state``, ``joint_states`` and a bag say.
"""

from __future__ import annotations

import json
import math
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from std_srvs.srv import Trigger

from saip_common.stamps import header_ns
from saip_experiments.bags import Bag
from saip_experiments.processes import installed_executable
from saip_experiments.runner import recorder_node
from saip_experiments.system import SystemClient, sleep_sim
from saip_msgs.msg import SaipState
from support.e2e import (
    CONTROLLER,
    System,
    assert_torques_safe,
    diagnostic_values,
    quat,
    running_system,
    settled,
    xyz,
)
from support.rosproc import ProcessGroup, isolate_this_process, wait_until

FAR_TARGET = (-0.45, 0.6, 0.45)  # about 1 m from the start pose (0.37, 0, 0.51)


@pytest.fixture
def system(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[System]:
    """Simulator and controller running in lockstep; controller overrides from the marker."""
    marker = request.node.get_closest_marker("controller")
    with running_system(tmp_path, controller=marker.args if marker else ()) as system:
        yield system


@pytest.mark.controller("e_max:=2.0")
def test_setpoint_one_metre_away_keeps_total_energy_under_e_max(system: System) -> None:
    start = system.states.snapshot()[-1]
    assert math.dist(xyz(start.tool_pose), FAR_TARGET) > 0.95
    system.client.send_pose(FAR_TARGET, quat(start.tool_pose))
    sleep_sim(system.states, 3.0)
    moving = [s for s in system.states.snapshot() if xyz(s.target_pose) == pytest.approx(
        FAR_TARGET)]
    assert len(moving) > 2000
    energy = np.array([s.energy_total for s in moving])
    assert energy.max() <= 2.0 * 1.02, f"E_tot peaked at {energy.max():.3f} J > E_max 2 J"
    assert min(s.stiffness_scale for s in moving) < 0.5  # the limiter did the work
    assert moving[-1].position_error < moving[0].position_error - 0.1  # and the arm went
    assert_torques_safe(system.commands.snapshot())


def test_e_max_change_applies_at_the_next_cycle_and_bad_values_are_refused(
    system: System,
) -> None:
    client = system.client
    client.sim("pause", True)
    count = settled(system.states)
    before = system.states.snapshot()[-1]
    assert before.e_max == 5.0
    (result,) = client.set_parameters(CONTROLLER, e_max=1.25)
    assert result.successful, result.reason
    client.sim("step")
    after = client.wait_for_messages(system.states, count + 1)[-1]
    assert header_ns(after) == header_ns(before) + 1_000_000  # the very next cycle
    assert after.e_max == 1.25

    (refused,) = client.set_parameters(CONTROLLER, e_max=-1.0)
    assert not refused.successful and "must be > 0" in refused.reason
    (wrong_type,) = client.set_parameters(CONTROLLER, e_max="high")
    assert not wrong_type.successful
    client.sim("pause", False)
    sleep_sim(system.states, 0.1)
    assert {s.e_max for s in system.states.snapshot()[-50:]} == {1.25}
    assert client.get_parameter(CONTROLLER, "e_max") == 1.25


@pytest.mark.controller("tank_mode:=hard", "e_max:=10.0",
                        "tank_energy_initial:=[0.06, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]")
def test_a_depleted_tank_isolates_its_joint(system: System) -> None:
    system.client.send_pose(FAR_TARGET, quat(system.states.snapshot()[-1].tool_pose))
    sleep_sim(system.states, 2.0)
    velocity = {header_ns(j): np.array(j.velocity) for j in system.joints.snapshot()}
    states = [s for s in system.states.snapshot() if header_ns(s) in velocity]
    depleted = [s for s in states if s.tank_depleted[0]]
    assert len(depleted) > 500, "joint A1's small tank should run dry"
    power = np.array([s.tau_tank[0] * velocity[header_ns(s)][0] for s in depleted])
    assert power.max() <= 1e-9, f"a depleted tank delivered {power.max()} W"
    assert min(s.tank_energy[0] for s in states) > -1e-3
    assert max(abs(s.tau_tank[1]) for s in depleted) > 0.1  # the other joints still work

    # An operator's refill (~/reset_tanks), with the simulator paused: the next cycle's state
    # shows every tank at tank_energy_initial, exactly (that step books nothing), and the one
    # before did not.
    initial = [0.06, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    system.client.sim("pause", True)
    count = settled(system.states)
    assert list(system.states.snapshot()[-1].tank_energy) != initial
    response = system.client.call(Trigger, f"{CONTROLLER}/reset_tanks", Trigger.Request())
    assert response.success, response.message
    system.client.sim("step")
    refilled = system.client.wait_for_messages(system.states, count + 1)[count]
    assert list(refilled.tank_energy) == initial
    system.client.sim("pause", False)
    wait_until(lambda: diagnostic_values(system.diagnostics.snapshot()[-1],
                                         "energy tanks")[2]["refills"] == "1",
               "the refill counted in /diagnostics", 30.0)


def test_the_bag_of_a_run_holds_every_message(system: System, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    topics = ["/joint_states", "/torque_command", f"{CONTROLLER}/state"]
    recorder = system.procs.start("recorder", [installed_executable("saip_tools", "record"),
                                               "-o", str(bag), *topics])
    for topic in topics:
        system.client.wait_for_subscription(topic, recorder_node(recorder), 60.0)
    system.client.send_pose((0.45, 0.1, 0.5), quat(system.states.snapshot()[-1].tool_pose))
    # A subscription in the graph is not yet matched by its publisher (discovery is
    # asymmetric): a loaded clean-clone CI run recorded its first command 230 ms (simulated)
    # after the state; each topic then records every message from its first one on.
    sleep_sim(system.states, 2.0)
    system.client.sim("pause", True)
    recorder.send(signal.SIGINT)
    assert recorder.wait(timeout_s=30.0) == 0, recorder.output()

    stamps: dict[str, list[int]] = {t: [] for t in topics}
    reader = Bag(bag)
    for message in reader.messages():
        stamps[message.topic].append(header_ns(reader.decode(message)))
    for topic, seen in stamps.items():
        assert len(seen) > 900, f"{topic}: only {len(seen)} messages"
        assert np.all(np.diff(seen) == 1_000_000), f"{topic} misses cycles"
    first = max(seen[0] for seen in stamps.values())
    last = min(seen[-1] for seen in stamps.values())
    common = [{s for s in seen if first <= s <= last} for seen in stamps.values()]
    assert common[0] == common[1] == common[2] and len(common[0]) > 900


def test_realtime_loop_answers_pauses_steps_and_writes_its_record(tmp_path: Path) -> None:
    """The realtime cycle thread takes commands itself; pause/step and the record still work."""
    isolate_this_process()
    record = tmp_path / "record.json"
    with ProcessGroup(tmp_path) as procs, SystemClient() as client:
        procs.start("saip_controller", [installed_executable("saip_controller")])
        sim = procs.start("lwr_sim", [installed_executable("lwr_sim"), "--ros-args",
                                      "-p", f"loop_record_file:={record}"])
        states = client.collect(SaipState, f"{CONTROLLER}/state")
        client.wait_for_messages(states, 1, timeout_s=60.0)
        sleep_sim(states, 0.2)
        client.sim("pause", True)
        count = settled(states)
        last = max(header_ns(s) for s in states.snapshot())
        client.sim("step")
        client.wait_for_messages(states, count + 1)
        settled(states)
        assert max(header_ns(s) for s in states.snapshot()) == last + 1_000_000  # one cycle
        client.sim("pause", False)
        sleep_sim(states, 0.5)
        sim.stop()
    data = json.loads(record.read_text())  # from the first answered cycle on
    assert data["cycles"] > 0 and data["answered"] > 0
    assert data["period"]["n"] > 0
