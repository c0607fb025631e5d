"""FRI 1.0 over UDP end to end: each remote side against a KRC played by the test (lwr_fri,
and saip_controller with ``link:=fri_udp``; every hostile datagram counted, logged, never
published nor answered), and the whole loop lwr_sim (as the KRC) <-> lwr_fri <->
saip_controller, or lwr_sim <-> saip_controller directly, in lockstep (the demo: the energies
and limits of the DDS loop) and in real time."""

from __future__ import annotations

import socket
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from lwr_description import JOINT_NAMES
from saip_common import fri_protocol as fri
from saip_experiments.analysis import read_bag, run_summary
from saip_experiments.demo import report
from saip_experiments.offline import run_offline
from saip_experiments.processes import RosProcess, installed_executable, wait_until
from saip_experiments.runner import free_udp_ports, run_scenario
from saip_experiments.scenario import Scenario, load_scenario, scenario_from_dict
from saip_experiments.system import Collector, SystemClient
from saip_msgs.msg import LinkStatus, TorqueCommand
from support.rosproc import REPO_ROOT, ProcessGroup, WaitTimeoutError, isolate_this_process

ANSWER_TIMEOUT_S = 2.0
Q = np.array([0.1, -0.2, 0.3, 1.9, -0.5, -1.2, 0.7])


def measurement(seq: int, t: float, q: np.ndarray = Q) -> bytes:
    record = fri.new_msr()
    record["head"]["sendSeqCount"] = seq
    intf = record["intf"]
    intf["timestamp"], intf["state"], intf["quality"] = t, fri.FriState.COMMAND, 3
    intf["desiredMsrSampleTime"] = intf["desiredCmdSampleTime"] = 0.001
    record["robot"]["power"] = 0x7F
    record["data"]["msrJntPos"] = q
    return record.tobytes()


class FakeKrc:
    """The test as the KRC: sends measurements from its socket, reads the answers."""

    def __init__(self, client: SystemClient, port: int, remote: tuple[str, int]) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.remote = remote
        self.client = client
        self.joints = client.collect(JointState, "/joint_states")

    def send(self, raw: bytes, sock: socket.socket | None = None) -> None:
        (sock or self.sock).sendto(raw, self.remote)

    def answer(self, timeout_s: float) -> bytes | None:
        self.sock.settimeout(timeout_s)
        try:
            return self.sock.recv(65536)
        except TimeoutError:
            return None

    def warm_up(self) -> int:
        """Send measurements until lwr_fri's joint states reach the test (DDS matching takes
        its time), then let its wait for their answers run out; returns the next seq."""
        seq = 1
        while not len(self.joints):
            self.send(measurement(seq, seq * 0.001, Q + 0.001 * seq))
            seq += 1
            time.sleep(0.1)
        time.sleep(ANSWER_TIMEOUT_S + 0.5)
        return seq

    def cycle(self, seq: int, t: float, effort: list[float],
              names: Sequence[str] = JOINT_NAMES) -> bytes | None:
        """One valid measurement; the joint state it gives is answered with ``effort`` for
        ``names``; the datagram lwr_fri then sends back (None if none within its answer
        timeout)."""
        count = len(self.joints)
        self.send(measurement(seq, t, Q + 0.001 * seq))
        wait_until(lambda: len(self.joints) > count, f"the joint state of seq {seq}", 30.0)
        state = self.joints.snapshot()[-1]
        assert state.header.stamp.nanosec == round(t * 1e9) % 1_000_000_000
        cmd = TorqueCommand(name=list(names), effort=effort)
        cmd.header.stamp = state.header.stamp
        self.client.publish(TorqueCommand, "/torque_command", cmd)
        return self.answer(ANSWER_TIMEOUT_S + 1.0)


def latest_counts(diagnostics: Collector, node: str) -> dict[str, str]:
    """A remote side's datagram counters as it last published them ({} before any)."""
    name = f"{node}: FRI datagrams"
    for msg in reversed(diagnostics.snapshot()):
        for status in msg.status:
            if status.name == name:
                return {kv.key: kv.value for kv in status.values}
    return {}


def wait_for_counts(diagnostics: Collector, expected: dict[str, str],
                    node: str = "lwr_fri") -> dict[str, str]:
    """A remote side's datagram counters once they read ``expected`` (all of them, as it last
    published them)."""
    try:
        wait_until(lambda: all(latest_counts(diagnostics, node).get(k) == v
                               for k, v in expected.items()), "the diagnostics counters", 30.0)
    except WaitTimeoutError:
        raise AssertionError(f"expected {expected}, got {latest_counts(diagnostics, node)}"
                             ) from None
    return latest_counts(diagnostics, node)


def commands_are_matched_by_name(krc: FakeKrc, diagnostics: Collector, k: int,
                                 effort: list[float]) -> None:
    """As lwr_sim and the controller match joints (saip_common.joint_order): a command in
    reverse order reaches the KRC in its own order; one with a joint named twice does not.
    ``k``: the next sequence number; uses two."""
    before = latest_counts(diagnostics, "lwr_fri")
    raw = krc.cycle(k, k * 0.001, effort[::-1], names=JOINT_NAMES[::-1])
    assert raw is not None
    assert np.array_equal(fri.decode_cmd(raw)["cmd"]["addJntTrq"], np.float32(effort))
    assert krc.cycle(k + 1, (k + 1) * 0.001, effort,
                     names=[*JOINT_NAMES[:6], JOINT_NAMES[0]]) is None
    wait_for_counts(diagnostics, {"rejected": str(int(before["rejected"]) + 1),
                                  "answered": str(int(before["answered"]) + 1),
                                  "accepted": str(k + 1)})


def backlog_is_published_in_order(node: RosProcess, krc: FakeKrc, diagnostics: Collector,
                                  k: int, effort: list[float]) -> None:
    """A backlog (here: queued while lwr_fri waits out its answer timeout): every measurement
    published, in stamp order; the newest answered. ``k``: the next sequence number."""
    assert node.running()
    before = latest_counts(diagnostics, "lwr_fri")
    superseded, answered = int(before["superseded"]), int(before["answered"])
    count = len(krc.joints)
    krc.send(measurement(k, k * 0.001))
    wait_until(lambda: len(krc.joints) > count, "the unanswered measurement's state", 30.0)
    krc.send(measurement(k + 1, (k + 1) * 0.001))
    krc.send(measurement(k + 2, (k + 2) * 0.001))
    wait_until(lambda: len(krc.joints) >= count + 3, "the backlog's joint states", 30.0)
    states = krc.joints.snapshot()[count:]
    assert [s.header.stamp.nanosec for s in states] == [seq * 1_000_000 % 1_000_000_000
                                                      for seq in (k, k + 1, k + 2)]
    cmd = TorqueCommand(name=list(JOINT_NAMES), effort=effort)
    cmd.header.stamp = states[-1].header.stamp
    krc.client.publish(TorqueCommand, "/torque_command", cmd)
    raw = krc.answer(ANSWER_TIMEOUT_S + 1.0)
    assert raw is not None and int(fri.decode_cmd(raw)["head"]["reflSeqCount"]) == k + 2
    wait_for_counts(diagnostics, {"superseded": str(superseded + 1),
                                  "answered": str(answered + 1), "accepted": str(k + 2)})


def test_lwr_fri_answers_its_krc_and_refuses_every_hostile_datagram(tmp_path: Path) -> None:
    isolate_this_process()
    listen, krc_port, foreign_port = free_udp_ports(3)
    with ProcessGroup(tmp_path) as procs, SystemClient() as client:
        node = procs.start("lwr_fri", [
            installed_executable("lwr_fri"), "--ros-args", "-p", f"listen_port:={listen}",
            "-p", f"krc_port:={krc_port}", "-p", f"answer_timeout:={ANSWER_TIMEOUT_S}",
            "-p", "status_decimation:=1", "-p", "diagnostics_period:=0.1",
            "-p", "thread_priority:=0"])
        client.wait_for_publisher("/joint_states", "lwr_fri", 60.0, node)
        status = client.collect(LinkStatus, "/lwr_sim/link_status")
        diagnostics = client.collect(DiagnosticArray, "/diagnostics")
        krc = FakeKrc(client, krc_port, ("127.0.0.1", listen))
        k = krc.warm_up()
        effort = [1.0, -2.0, 3.5, 0.25, -0.5, 0.0, 7.0]
        raw = krc.cycle(k, k * 0.001, effort)
        assert raw is not None
        answer = fri.decode_cmd(raw)
        assert int(answer["head"]["reflSeqCount"]) == k
        assert np.array_equal(answer["cmd"]["addJntTrq"], np.float32(effort))
        assert fri.CmdFlags.JNTTRQ in fri.CmdFlags(int(answer["cmd"]["cmdFlags"]))
        state = krc.joints.snapshot()[-1]
        np.testing.assert_allclose(state.velocity, np.full(7, 1.0), rtol=1e-3)  # 1 mrad / ms

        k += 1
        good = measurement(k, k * 0.001)
        nan = bytearray(good)
        nan[216:220] = np.float32(np.nan).tobytes()  # msrJntPos[0]
        foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        foreign.bind(("127.0.0.1", foreign_port))
        hostile = [(good[:-4], krc.sock), (good + bytes(4), krc.sock),
                   (good[:6] + b"\x05\x20" + good[8:], krc.sock), (bytes(nan), krc.sock),
                   (measurement(k - 1, 0.0), krc.sock), (measurement(k - 2, 0.0), krc.sock),
                   (measurement(k, 3e9), krc.sock), (measurement(k + 1, 3e9), krc.sock),
                   (good, foreign)]
        published = len(krc.joints)
        for raw_bad, sock in hostile:
            krc.send(raw_bad, sock)
        assert krc.answer(0.5) is None  # none of them is answered
        raw = krc.cycle(k, k * 0.001, effort)  # the stream goes on with the next valid one
        assert raw is not None and int(fri.decode_cmd(raw)["head"]["reflSeqCount"]) == k
        assert len(krc.joints) == published + 1  # nothing hostile was published
        foreign.settimeout(0.2)
        with pytest.raises(TimeoutError):
            foreign.recv(65536)  # and nothing went to the foreign sender
        k += 1
        for _ in range(100):  # a flood from the foreign sender: once it is over,
            krc.send(measurement(k, k * 0.001), foreign)  # the stream goes on
        time.sleep(1.0)
        assert krc.cycle(k, k * 0.001, effort) is not None

        # A torque that is not finite, and one for another stamp: the KRC gets nothing.
        assert krc.cycle(k + 1, (k + 1) * 0.001, [float("nan"), *effort[1:]]) is None
        assert krc.cycle(k + 2, (k + 2) * 0.001, effort) is not None
        wait_until(lambda: status.snapshot() and status.snapshot()[-1].rejected == 1,
                   "the rejected torque in the link status", 30.0)
        expected = {"wrong_size": "2", "wrong_datagram_id": "1", "not_finite": "1",
                    "repeated_sequence": "1", "old_sequence": "1", "bad_timestamp": "2",
                    "rejected": "1", "answered": "4", "accepted": str(k + 2)}
        counts = wait_for_counts(diagnostics, expected)
        # the kernel may drop part of a burst when the socket buffer is full: that is UDP
        assert 50 < int(counts["foreign_sender"]) <= 101
        commands_are_matched_by_name(krc, diagnostics, k + 3, effort)
        backlog_is_published_in_order(node, krc, diagnostics, k + 5, effort)
        log = node.output()
        for logged in (*(f"refused ({reason})" for reason in (
                "wrong_size", "wrong_datagram_id", "not_finite", "repeated_sequence",
                "old_sequence", "bad_timestamp", "foreign_sender")),
                "torque command rejected (not finite)", "torque command rejected (joint names ["):
            assert logged in log, logged
        foreign.close()
        krc.sock.close()


def test_the_controller_as_the_remote_side_answers_its_krc_and_refuses_hostile_datagrams(
    tmp_path: Path,
) -> None:
    """saip_controller with link:=fri_udp: each measurement stepped and answered in its own
    cycle (the reflected sequence, a finite torque without gravity), the observers' topics
    published, every hostile datagram refused as lwr_fri refuses it (the same endpoint), and
    gravity by the controller refused at run time: the KRC adds its own."""
    isolate_this_process()
    listen, krc_port, foreign_port = free_udp_ports(3)
    with ProcessGroup(tmp_path) as procs, SystemClient() as client:
        node = procs.start("saip_controller", [
            installed_executable("saip_controller"), "--ros-args", "-p", "link:=fri_udp",
            "-p", f"listen_port:={listen}", "-p", f"krc_port:={krc_port}",
            "-p", "status_decimation:=1", "-p", "state_timeout:=60.0",
            "-p", "diagnostics_period:=0.2", "-p", "thread_priority:=0"])
        client.wait_for_publisher("/joint_states", "saip_controller", 60.0, node)
        status = client.collect(LinkStatus, "/lwr_sim/link_status")
        diagnostics = client.collect(DiagnosticArray, "/diagnostics")
        commands = client.collect(TorqueCommand, "/torque_command")
        krc = FakeKrc(client, krc_port, ("127.0.0.1", listen))
        krc.send(measurement(1, 0.001, Q))  # a session's first: no velocity, no answer
        assert krc.answer(0.5) is None
        seq = 2
        while not len(krc.joints):  # until the observers' topics reach the test
            krc.send(measurement(seq, seq * 0.001, Q + 0.001 * (seq - 1)))
            raw = krc.answer(5.0)
            assert raw is not None, f"no answer to seq {seq}"
            answer = fri.decode_cmd(raw)
            assert int(answer["head"]["reflSeqCount"]) == seq
            assert np.isfinite(answer["cmd"]["addJntTrq"]).all()
            seq += 1
            time.sleep(0.05)
        state = krc.joints.snapshot()[-1]
        np.testing.assert_allclose(state.velocity, np.full(7, 1.0), rtol=1e-3)  # 1 mrad / ms
        wait_until(lambda: len(commands) > 0 and len(status) > 0, "torque_command, link status",
                   30.0)
        assert status.snapshot()[-1].mode == LinkStatus.MODE_COMMAND

        good = measurement(seq, seq * 0.001, Q + 0.001 * (seq - 1))
        nan = bytearray(good)
        nan[216:220] = np.float32(np.nan).tobytes()  # msrJntPos[0]
        foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        foreign.bind(("127.0.0.1", foreign_port))
        for raw_bad, sock in ((good[:-4], krc.sock), (good[:6] + b"\x05\x20" + good[8:],
                                                        krc.sock),
                              (bytes(nan), krc.sock), (measurement(seq - 1, 0.0), krc.sock),
                              (measurement(seq - 2, 0.0), krc.sock),
                              (measurement(seq, 3e9), krc.sock),
                              (measurement(seq + 1, 3e9), krc.sock), (good, foreign)):
            krc.send(raw_bad, sock)
        assert krc.answer(0.5) is None  # none of them is answered
        krc.send(good)  # the stream goes on with the next valid one
        raw = krc.answer(5.0)
        assert raw is not None and int(fri.decode_cmd(raw)["head"]["reflSeqCount"]) == seq
        foreign.settimeout(0.2)
        with pytest.raises(TimeoutError):
            foreign.recv(65536)
        counts = wait_for_counts(diagnostics, {
            "wrong_size": "1", "wrong_datagram_id": "1", "not_finite": "1",
            "repeated_sequence": "1", "old_sequence": "1", "bad_timestamp": "2",
            "foreign_sender": "1", "answered": str(seq - 1),
            "accepted": str(seq)}, "saip_controller")
        assert counts["unanswered"] == "0"

        results = client.set_parameters("saip_controller", gravity_compensation="controller")
        assert not results[0].successful and "the KRC compensates gravity" in results[0].reason
        assert client.get_parameter("saip_controller", "gravity_compensation") == "robot"
        assert node.running()
        log = node.output()
        for reason in ("wrong_size", "wrong_datagram_id", "not_finite", "repeated_sequence",
                       "old_sequence", "bad_timestamp", "foreign_sender"):
            assert f"refused ({reason})" in log
        foreign.close()
        krc.sock.close()


def _limits_hold(summary: dict) -> None:
    assert summary["energy_total_peak_over_e_max_j"] <= 1e-9
    assert summary["power_peak_over_p_max_w"] <= 1e-9


def short_demo() -> Scenario:
    """The demo's scene and parameters, its moves in 4 s instead of 11: straight into the
    phantom (contact peaks near 260 N at about 1.1 s), E_max lowered while it presses, return."""
    demo = load_scenario(REPO_ROOT / "config" / "demo.yaml")
    return scenario_from_dict({
        "name": "demo_short", "duration": 4.0, "sim": dict(demo.sim),
        "controller": dict(demo.controller),
        "events": [{"t": 0.3, "label": "behind the phantom", "pose": {"xyz": [0.80, 0.0, 0.45]}},
                   {"t": 2.0, "label": "e_max 1 J", "set": {"e_max": 1.0}},
                   {"t": 3.0, "label": "return", "pose": {"xyz": [0.35, -0.30, 0.50]}}]})


@pytest.fixture(scope="module")
def dds_demo_summary() -> dict:
    """The short demo's summary over DDS, once for both links: the offline runner's, the
    torques of a DDS lockstep run bit for bit from its first answered state 1 on
    (test_experiments), in a tenth of its wall time."""
    offline = run_offline(short_demo(), first_answer_cycle=1, on_progress=lambda _: None)
    return run_summary(offline.series, offline.event_cycles)


@pytest.mark.parametrize("link", ["fri_udp", "fri_udp_direct"])
def test_the_demo_in_lockstep_over_udp_gives_the_energies_and_limits_of_dds(
    tmp_path: Path, link: str, dds_demo_summary: dict,
) -> None:
    """Not bit for bit: FRI carries float32 positions and no velocity (the remote side
    differentiates), so the runs differ by rounding; contact and energies agree to 1e-3 or
    better, through lwr_fri or with the controller as the remote side."""
    isolate_this_process()
    result = run_scenario(short_demo(), tmp_path / link, "lockstep", on_progress=lambda _: None,
                          link=link)
    udp = run_summary(read_bag(result.bag), result.event_cycles)
    dds = dds_demo_summary
    assert dds["contact_force_peak_n"] > 100.0  # the arm did press into the phantom
    for s in (dds, udp):
        _limits_hold(s)
    assert udp["events"] == dds["events"]
    for key in ("energy_total_peak_j", "power_manipulator_peak_w", "e_max_at_peak_j",
                "p_max_at_peak_w", "contact_force_peak_n", "phantom_energy_j",
                "phantom_power_peak_w"):
        assert udp[key] == pytest.approx(dds[key], rel=1e-3), key
    assert udp["contact_force_peak_t_s"] == pytest.approx(dds["contact_force_peak_t_s"],
                                                          abs=0.0015)
    np.testing.assert_allclose(udp["tank_energy_min_j"], dds["tank_energy_min_j"], atol=1e-3)
    for key in ("energy_limit_active_fraction", "power_limit_active_fraction"):
        assert udp[key] == pytest.approx(dds[key], abs=0.01), key


@pytest.mark.parametrize(("link", "cycle"), [("fri_udp", 0.003), ("fri_udp_direct", 0.001)])
def test_the_loop_over_udp_runs_in_real_time(tmp_path: Path, link: str, cycle: float) -> None:
    """Real time, paced by the wall clock: the link enters command mode through the remote
    side, the arm moves to the target, and the limits hold. Through lwr_fri at a 3 ms FRI
    cycle (FRI allows 1 to 100 ms): the extra process in the loop costs this loaded 2-core
    machine more than a 1 ms cycle's latency budget; with the controller as the remote side
    at FRI's 1 ms (docs/performance.md, make bench --link). How long the link holds command
    mode is a benchmark figure, not asserted here: the machine's own load decides it (0.45
    through lwr_fri in one clean-clone CI run)."""
    isolate_this_process()
    scenario = scenario_from_dict({
        "name": "udp_realtime", "duration": 5.0,
        "sim": {"cycle_time": cycle},
        "controller": {"control_period": cycle, "e_max": 2.0, "p_max": 2.0},
        "events": [{"t": 0.5, "label": "go", "pose": {"xyz": [0.45, -0.2, 0.45]}}]})
    result = run_scenario(scenario, tmp_path / "run", "realtime", on_progress=lambda _: None,
                          link=link)
    summary = report(result, scenario)
    _limits_hold(summary)
    loop = summary["loop"]
    assert loop["cycles"] > 500 and loop["first_command_after_s"] is not None, loop
    assert summary["link"]["command_mode_fraction"] > 0.0  # as lwr_fri saw it
    state = read_bag(result.bag)["/saip_controller/state"]
    error = state["position_error"]  # to the target, which moved 0.2 m once the link was up
    assert error.max() > 0.1 and error[-1] < 0.5 * error.max(), (error.max(), error[-1])


@pytest.mark.parametrize(("node", "base", "cases"), [
    ("lwr_fri", [], [(["krc_host:=no-such-host.invalid"], "not a resolvable host"),
                     (["listen_port:={port}"], "cannot bind"),
                     (["answer_timeout:=-1.0"], "answer_timeout")]),
    ("saip_controller", ["link:=fri_udp"], [
        (["gravity_compensation:=controller"], "the KRC compensates gravity"),
        (["listen_port:={port}"], "cannot bind"),
        (["krc_host:=no-such-host.invalid"], "not a resolvable host")]),
])
def test_each_remote_side_refuses_bad_start_up_parameters_with_their_reason(
    tmp_path: Path, node: str, base: list[str], cases: list[tuple[list[str], str]],
) -> None:
    """lwr_fri, and the controller as the remote side (which also refuses gravity by itself:
    the KRC adds its own): exit 2 with the reason."""
    isolate_this_process()
    (port,) = free_udp_ports(1)
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("0.0.0.0", port))
    try:
        with ProcessGroup(tmp_path) as procs:
            for args, reason in cases:
                params = [*base, *(item.format(port=port) for item in args)]
                proc = procs.start(node, [installed_executable(node), "--ros-args",
                                          *(a for item in params for a in ("-p", item))])
                assert proc.wait(timeout_s=60.0) == 2
                assert reason in proc.output(), proc.output()
    finally:
        taken.close()
