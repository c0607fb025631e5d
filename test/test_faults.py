"""Faults of the running loop, end to end over DDS in lockstep: the arm stays safe.

Killed and restarted nodes, a lossy link, input floods and a killed recorder, each on the real
executables (README, "Failure behaviour"). Lockstep makes cycle counts exact whatever the
machine's load; every test checks that each torque sent was finite and within the axis limits.
"""

from __future__ import annotations

import itertools
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from test_recorder import mcap_file, scan_mcap

from saip_common.stamps import header_ns
from saip_experiments.processes import WaitTimeoutError, installed_executable, wait_until
from saip_experiments.runner import recorder_node
from saip_experiments.system import sleep_sim
from saip_msgs.msg import LinkStatus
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

NODES = Path(__file__).resolve().parent / "nodes"
TARGET = (0.45, 0.15, 0.45)  # a short reach from the start pose (0.37, 0, 0.51)
NO_BURST_N_M = 1.0  # holding the pose found needs ~0 N·m (gravity by the robot)


def command_mode(system: System) -> bool:
    return bool(system.link.snapshot()) and system.link.snapshot()[-1].mode == \
        LinkStatus.MODE_COMMAND


def wait_for_command_mode(system: System) -> None:
    wait_until(lambda: command_mode(system), "command mode", 60.0)


def move_towards_target(system: System, seconds: float) -> None:
    system.client.send_pose(TARGET, quat(system.states.snapshot()[-1].tool_pose))
    sleep_sim(system.states, seconds)


def test_a_killed_controller_is_braked_and_a_restarted_one_starts_from_a_fresh_state(
    tmp_path: Path,
) -> None:
    misses = 10
    tanks = "tank_energy_initial:=[1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]"
    with running_system(tmp_path, controller=[tanks], sim=[
            "lockstep_timeout:=0.02", f"max_consecutive_misses:={misses}"]) as system:
        wait_for_command_mode(system)
        move_towards_target(system, 0.3)
        system.procs.processes[-1].kill()  # the controller, mid-motion
        wait_until(lambda: system.link.snapshot()[-1].mode == LinkStatus.MODE_MONITOR,
                   "the watchdog", 60.0)
        settled(system.commands)
        last_answered = max(header_ns(c) for c in system.commands.snapshot()) // 1_000_000
        stop = next(s for s in system.link.snapshot()
                    if s.mode == LinkStatus.MODE_MONITOR
                    and header_ns(s) // 1_000_000 > last_answered)
        assert stop.reason == "command_timeout" and stop.braking
        assert stop.consecutive_misses == misses
        # counted on the simulator's side: a SIGKILL can land between the command's delivery
        # to the simulator and to this test's subscriber
        answered = max(header_ns(s) for s in system.link.snapshot()
                       if s.consecutive_misses == 0 and header_ns(s) < header_ns(stop))
        assert (header_ns(stop) - answered) // 1_000_000 <= misses + 1

        system.client.sim("pause", True)
        settled(system.commands)
        old = len(system.commands), len(system.states)
        killed = system.client.subscriptions_of("/joint_states", "saip_controller")
        system.client.wait_for_subscription("/joint_states", "saip_controller", 60.0,
                                            system.start_controller(), stale=killed)
        time.sleep(1.0)
        silent = len(system.commands) - old[0]  # running, but no state yet: no command
        system.client.sim("pause", False)
        system.client.wait_for_messages(system.states, old[1] + 1, timeout_s=60.0)
        wait_for_command_mode(system)
        sleep_sim(system.states, 0.5)
        new_commands = system.commands.snapshot()[old[0]:]
        new_states = system.states.snapshot()[old[1]:]
        assert_torques_safe(system.commands.snapshot())
    assert silent == 0, f"{silent} commands before the restarted controller had a state"
    first = new_states[0]
    np.testing.assert_allclose(first.tank_energy, [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
                               atol=1e-9)  # the documented policy: every start, full tanks
    assert xyz(first.target_pose) == pytest.approx(xyz(first.tool_pose), abs=1e-4)  # held
    worst = np.abs([c.effort for c in new_commands]).max()
    assert worst < NO_BURST_N_M, f"{worst:.3f} N·m at reconnection"


def test_a_killed_simulator_is_reported_and_its_restart_meets_no_torque_burst(
    tmp_path: Path,
) -> None:
    with running_system(tmp_path) as system:
        wait_for_command_mode(system)
        move_towards_target(system, 1.0)  # the old target is far from the restarted arm
        system.procs.processes[0].kill()  # the simulator
        settled(system.commands)
        start = len(system.diagnostics)

        def error_reported() -> bool:
            return any(diagnostic_values(m, "control loop")[0] == 2
                       for m in system.diagnostics.snapshot()[start:])

        wait_until(error_reported, "an ERROR control loop status", 30.0)
        old = len(system.commands), len(system.states)
        system.start_sim()
        system.client.wait_for_messages(system.states, old[1] + 1, timeout_s=60.0)
        wait_for_command_mode(system)
        sleep_sim(system.states, 0.5)
        new_commands = system.commands.snapshot()[old[0]:]
        first = system.states.snapshot()[old[1]]
        wait_until(lambda: diagnostic_values(system.diagnostics.snapshot()[-1],
                                             "control loop")[2]["state_restarts"] == "1",
                   "state_restarts = 1", 30.0)
        assert_torques_safe(system.commands.snapshot())
    assert xyz(first.target_pose) == pytest.approx(xyz(first.tool_pose), abs=1e-4)  # no pull
    worst = np.abs([c.effort for c in new_commands]).max()
    assert worst < NO_BURST_N_M, f"{worst:.3f} N·m at reconnection"


def test_a_lossy_link_shows_in_its_quality_and_brakes_the_arm_when_unacceptable(
    tmp_path: Path,
) -> None:
    remaps = ["joint_states:=/lossy/joint_states", "torque_command:=/lossy/torque_command"]
    with running_system(tmp_path, sim=["lockstep_timeout:=0.03"], sim_remaps=remaps,
                        start_controller=False) as system:
        relay = system.procs.start("relay", [installed_executable("saip_tools", "lossy_relay"),
                                             "--drop", "0.0", "--seed", "7"])
        for topic in ("/lossy/joint_states", "/torque_command"):  # both ways relayed
            system.client.wait_for_subscription(topic, "lossy_relay", 60.0, relay)
        system.start_controller()
        system.client.wait_for_messages(system.states, 1, timeout_s=60.0)
        wait_for_command_mode(system)
        move_towards_target(system, 0.2)

        (result,) = system.client.set_parameters("/lossy_relay", drop=0.02)
        assert result.successful
        lossy_from = len(system.link)
        sleep_sim(system.states, 1.0)
        lossy = system.link.snapshot()[lossy_from:]
        (result,) = system.client.set_parameters("/lossy_relay", drop=0.4)
        wait_until(lambda: system.link.snapshot()[-1].mode == LinkStatus.MODE_MONITOR,
                   "monitor mode on a bad link", 60.0)
        stopped = system.link.snapshot()[-1]
        relay.send(signal.SIGINT)
        assert relay.wait() == 0
        states = system.states.snapshot()
        assert_torques_safe(system.commands.snapshot())
    assert lossy[-1].total_misses - lossy[0].total_misses > 5  # lost messages are misses
    assert min(s.quality for s in lossy) < LinkStatus.QUALITY_PERFECT
    assert all(s.mode == LinkStatus.MODE_COMMAND for s in lossy)  # 2 % each way: bridged
    assert stopped.braking and stopped.reason in ("quality", "command_timeout")
    dropped = [int(line.rsplit(" ", 1)[1]) for line in relay.output().splitlines()
               if ", dropped " in line]
    assert len(dropped) == 2 and min(dropped) > 0, relay.output()  # both ways lost messages
    energy = np.array([s.energy_total - s.e_max for s in states])
    assert energy.max() <= 1e-6, "a lossy link let E_tot exceed E_max"


def test_a_setpoint_flood_at_10_khz_does_not_disturb_the_loop(tmp_path: Path) -> None:
    count = 10_000
    # Lockstep: a state is missed only if its answer takes longer than lockstep_timeout. On a
    # loaded 2-core machine the flood's own CPU delayed two answers past the default 1 s
    # (clean-clone CI); with 5 s, "no miss" still means that every state was answered.
    with running_system(tmp_path, sim=["lockstep_timeout:=5.0"]) as system:
        wait_for_command_mode(system)
        start_pose = system.states.snapshot()[-1].tool_pose
        last = (xyz(start_pose)[0], xyz(start_pose)[1] + 0.02, xyz(start_pose)[2])
        misses_before = system.link.snapshot()[-1].total_misses
        flood = system.procs.start("flood", [
            sys.executable, str(NODES / "setpoint_flood.py"), str(count), "10000",
            *(str(v) for v in (*last, *quat(start_pose)))])
        flood.wait_for_output("sent", timeout_s=60.0)
        report = flood.output().split("sent ")[1].split()
        send_rate, probes = float(report[2]), int(report[5])
        assert flood.wait() == 0
        sleep_sim(system.states, 1.5)
        seen: list[int] = []

        def accounted() -> bool:  # each setpoint read or superseded unread, once reported
            values = diagnostic_values(system.diagnostics.snapshot()[-1], "inputs")[2]
            seen.append(int(values["setpoints_received"]) + int(values["setpoints_superseded"]))
            # the probes before the flood: at least one read, the first sets the baseline
            return 0.99 * count < seen[-1] <= count + probes

        try:
            wait_until(accounted, "the setpoints accounted for in /diagnostics", 30.0)
        except WaitTimeoutError:
            pytest.fail(f"{seen[-1]} of {count} setpoints (+{probes} probes) accounted for")
        link = system.link.snapshot()[-1]
        inputs = [diagnostic_values(m, "inputs") for m in system.diagnostics.snapshot()]
        final = system.states.snapshot()[-1]
        assert_torques_safe(system.commands.snapshot())
    assert send_rate > 2_000, f"the flood reached only {send_rate:.0f} setpoints/s"
    assert link.total_misses == misses_before and link.mode == LinkStatus.MODE_COMMAND
    assert xyz(final.target_pose) == last  # the newest setpoint wins
    rates = [float(values["setpoint_rate_hz"]) for _, _, values in inputs]
    flagged = [message for level, message, _ in inputs if "only the newest" in message]
    assert max(rates) > 1_000 and flagged, f"flood not reported: rates {rates}"


def test_parameter_changes_at_100_hz_each_apply_at_a_cycle_boundary(tmp_path: Path) -> None:
    with running_system(tmp_path, controller=["e_max:=2.0", "p_max:=2.0"]) as system:
        wait_for_command_mode(system)
        system.client.send_pose((-0.45, 0.6, 0.45), quat(system.states.snapshot()[-1].tool_pose))
        misses_before = system.link.snapshot()[-1].total_misses
        first = len(system.states)
        results = []
        t0 = time.perf_counter()
        for i in range(200):  # 2 s at 100 Hz, one parameter per request like `ros2 param set`
            while time.perf_counter() - t0 < i * 0.01:
                time.sleep(0.0005)
            results += system.client.set_parameters(CONTROLLER, e_max=1.0 if i % 2 else 2.0)
        rate = 200 / (time.perf_counter() - t0)
        sleep_sim(system.states, 0.2)
        states = system.states.snapshot()[first:]
        link = system.link.snapshot()[-1]

        def changes_reported() -> int:  # /diagnostics comes every diagnostics_period
            values = diagnostic_values(system.diagnostics.snapshot()[-1], "inputs")[2]
            return int(values["parameter_changes"])

        wait_until(lambda: changes_reported() >= 200, "200 parameter changes reported", 30.0)
        assert_torques_safe(system.commands.snapshot())
    assert all(r.successful for r in results), f"refused at {rate:.0f} changes/s"
    assert {s.e_max for s in states} == {1.0, 2.0}
    switches = sum(a.e_max != b.e_max for a, b in itertools.pairwise(states))
    assert switches > 20  # the changes reached the loop while it ran
    for s in states:  # each cycle obeys the E_max it ran with (spring off if T_K > E_max)
        assert s.energy_total <= s.e_max + 1e-6 or s.stiffness_scale == 0.0
        assert s.power_manipulator <= s.p_max + 1e-6
    assert link.total_misses == misses_before


def test_a_sigkilled_recorder_leaves_every_flushed_message_readable(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with running_system(tmp_path) as system:
        recorder = system.procs.start("recorder", [installed_executable("saip_tools", "record"),
                                                   "-o", str(bag), "/joint_states"])
        system.client.wait_for_subscription("/joint_states", recorder_node(recorder), 60.0)
        move_towards_target(system, 1.0)
        system.client.sim("pause", True)
        settled(system.joints)
        time.sleep(2.5)  # past the recorder's 1 s flush interval: everything is on disk
        recorder.kill()
        published = sorted(header_ns(j) for j in system.joints.snapshot())
    typestore = get_typestore(Stores.ROS2_JAZZY)
    recorded = [header_ns(typestore.deserialize_cdr(d, "sensor_msgs/msg/JointState"))
                for d in scan_mcap(mcap_file(bag)).topic_data("/joint_states")]
    assert len(recorded) > 500
    # from its first message on, every cycle's state is there (the simulator stamps each
    # cycle 1 ms on), up to the last one published
    assert np.all(np.diff(recorded) == 1_000_000), "the bag has a gap"
    assert recorded[-1] == published[-1]
