"""Bad inputs and faults, end to end over DDS: refused, counted, and the arm stays safe.

The README's "Failure behaviour" table lists each case; every one is asserted here on the real
node executables. Two set-ups:

- the controller alone, the test playing the robot (it publishes ``joint_states`` itself), so
  every malformed state and every stamp can be chosen exactly;
- the simulator in lockstep with the controller, for faults of the running loop.

Every test also checks the torques that went out: finite and within the axis limits.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Iterator

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from lwr_description import JOINT_NAMES, urdf_path
from saip_common.stamps import header_ns
from saip_experiments.processes import installed_executable, wait_until
from saip_experiments.system import SystemClient
from saip_msgs.msg import SaipState, TorqueCommand
from support.e2e import (
    CONTROLLER,
    assert_torques_safe,
    diagnostic_values,
    ros_args,
    xyz,
)
from support.rosproc import ProcessGroup, isolate_this_process

# Distinct values per joint, so that a reading by position instead of by name shows.
Q0 = np.array([0.1, 0.2, 0.3, 1.2, 0.4, -0.9, 0.5])
STATE_TIMEOUT_S = 5.0  # long, so that the test's own pacing never looks like a lost stream
DIAGNOSTICS_WAIT_S = 10.0


class FakeRobot:
    """Plays the robot for a controller started alone: sends states, reads answers."""

    def __init__(self, client: SystemClient) -> None:
        self.client = client
        self.commands = client.collect(TorqueCommand, "/torque_command")
        self.states = client.collect(SaipState, f"{CONTROLLER}/state")
        self.diagnostics = client.collect(DiagnosticArray, "/diagnostics")
        self.stamp_ms = 100_000  # far from 0: a jump 60 s back stays positive
        self.refused: Counter[str] = Counter()  # what this test expects refused so far

    def send(self, q: np.ndarray = Q0, qd: np.ndarray | None = None,
             names: list[str] | None = None, stamp_ms: int | None = None) -> int:
        """Publish one joint state; returns its stamp [ns]. Next stamp: 1 ms later."""
        self.stamp_ms = self.stamp_ms + 1 if stamp_ms is None else stamp_ms
        msg = JointState(name=list(JOINT_NAMES) if names is None else names,
                         position=[float(v) for v in q],
                         velocity=[0.0] * len(q) if qd is None else [float(v) for v in qd])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.stamp_ms, 1000)
        msg.header.stamp.nanosec *= 1_000_000
        self.client.publish(JointState, "/joint_states", msg)
        return self.stamp_ms * 1_000_000

    def answer(self, stamp: int) -> tuple[TorqueCommand, SaipState]:
        """The command and ~/state answering the state of this stamp."""
        def find() -> tuple[TorqueCommand, SaipState] | None:
            command = next((c for c in self.commands.snapshot() if header_ns(c) == stamp), None)
            state = next((s for s in self.states.snapshot() if header_ns(s) == stamp), None)
            return (command, state) if command and state else None
        return wait_until(find, f"the answer to the state stamped {stamp} ns")

    def inputs(self) -> dict[str, str]:
        """Key/values of the newest 'inputs' diagnostics status."""
        return diagnostic_values(self.diagnostics.snapshot()[-1], "inputs")[2]

    def fresh_inputs(self) -> dict[str, str]:
        """The 'inputs' status of a report begun after this call (the second one from now)."""
        reports = len(self.diagnostics)
        wait_until(lambda: len(self.diagnostics) > reports + 1, "a fresh /diagnostics",
                   DIAGNOSTICS_WAIT_S)
        return self.inputs()

    def expect_refused(self, kind: str) -> None:
        """Wait until /diagnostics counts one more refusal of this kind."""
        self.refused[kind] += 1
        key, want = f"refused_{kind}", str(self.refused[kind])
        wait_until(lambda: self.diagnostics.snapshot()
                   and self.inputs().get(key) == want,
                   f"/diagnostics {key} = {want}", DIAGNOSTICS_WAIT_S)

    def assert_unanswered_since(self, count: int) -> None:
        """No command went out since the collector held ``count`` commands."""
        assert len(self.commands) == count, "a refused state was answered"


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FakeRobot]:
    """One controller for the module's tests, fed by the test; counters accumulate."""
    isolate_this_process()
    with ProcessGroup(tmp_path_factory.mktemp("lone")) as procs, SystemClient() as client:
        procs.start("saip_controller", [installed_executable("saip_controller"), *ros_args(
            f"state_timeout:={STATE_TIMEOUT_S}", "diagnostics_period:=0.2")])
        fake = FakeRobot(client)
        wait_until(lambda: len(fake.diagnostics) > 0, "the controller's diagnostics", 60.0)
        fake.answer(fake.send())
        yield fake
        assert_torques_safe(fake.commands.snapshot())


def test_diagnostics_come_every_diagnostics_period(robot: FakeRobot) -> None:
    """Started with diagnostics_period:=0.2: reports 0.2 s apart on the controller's clock,
    where the default period gives 1 s (its range is checked at start-up:
    test_node_executables). The gaps, not a count in a window of the test's time: a loaded
    machine can delay a report, never bring one forward."""
    start = len(robot.diagnostics)
    wait_until(lambda: len(robot.diagnostics) >= start + 6, "six fresh reports", 30.0)
    gaps = np.diff([header_ns(m) for m in robot.diagnostics.snapshot()[start:]]) * 1e-9
    assert gaps.min() >= 0.19 and np.median(gaps) < 0.5, gaps


def test_malformed_joint_states_are_refused_counted_and_never_answered(
    robot: FakeRobot,
) -> None:
    names = list(JOINT_NAMES)
    nan_q, inf_qd = Q0.copy(), np.zeros(7)
    nan_q[2], inf_qd[5] = math.nan, math.inf
    cases = [
        ("state_not_finite", {"q": nan_q}),
        ("state_not_finite", {"qd": inf_qd}),
        ("state_malformed", {"q": Q0[:6], "names": names}),
        ("state_names", {"q": Q0[:6], "names": names[:6]}),
        ("state_names", {"names": [*names[:6], "lwr_a7_joint"]}),
        ("state_names", {"names": [*names[:6], names[0]]}),
    ]
    count = len(robot.commands)
    for kind, fields in cases:
        robot.send(**fields)
        robot.expect_refused(kind)
    robot.assert_unanswered_since(count)
    command, _ = robot.answer(robot.send())  # the next good state is answered
    assert list(command.name) == names


def test_reordered_joint_names_are_matched_by_name(robot: FakeRobot) -> None:
    _, held = robot.answer(robot.send())  # at rest on the held pose: no torque
    order = [6, 2, 0, 5, 1, 4, 3]
    command, state = robot.answer(robot.send(q=Q0[order],
                                             names=[JOINT_NAMES[i] for i in order]))
    assert list(command.name) == list(JOINT_NAMES)  # answered in the model's order
    assert np.abs(command.effort).max() < 1e-6  # read by position it would pull hard
    assert xyz(state.tool_pose) == pytest.approx(xyz(held.tool_pose), abs=1e-12)
    # and the controller counted no refusal of a state for it: only those the module expected
    counted = {k: int(v) for k, v in robot.fresh_inputs().items() if k.startswith("refused_state")}
    assert counted == {f"refused_{k}": n for k, n in robot.refused.items()
                       if k.startswith("state") and n}


def test_out_of_order_stamps_are_refused_and_a_jump_holds_the_pose(robot: FakeRobot) -> None:
    robot.answer(robot.send())
    last, count = robot.stamp_ms, len(robot.commands)
    robot.send(stamp_ms=last - 1)  # older
    robot.expect_refused("state_out_of_order")
    robot.assert_unanswered_since(count)
    robot.answer(robot.send(stamp_ms=last + 1))  # in between, the stream stays live
    count = len(robot.commands)
    robot.send(stamp_ms=last + 1)  # repeated
    robot.expect_refused("state_out_of_order")
    robot.assert_unanswered_since(count)
    restarts = _loop_values(robot)["state_restarts"]

    # stamps far in the past (a replay, a restarted robot): a new session from here
    moved = Q0 + 0.05
    command, state = robot.answer(robot.send(q=moved, stamp_ms=robot.stamp_ms - 60_000))
    assert np.abs(command.effort).max() < 1e-6  # the pose found is held, nothing pulls
    assert xyz(state.target_pose) == pytest.approx(xyz(state.tool_pose), abs=1e-12)
    robot.answer(robot.send(q=moved))  # and the stream goes on from the new stamps
    wait_until(lambda: int(_loop_values(robot)["state_restarts"]) == int(restarts) + 1,
               "state_restarts counted", DIAGNOSTICS_WAIT_S)
    robot.answer(robot.send(q=moved))
    time.sleep(1.5)  # a diagnostics period: in-order states after the jump start no session
    assert int(_loop_values(robot)["state_restarts"]) == int(restarts) + 1


def test_a_silent_robot_turns_the_loop_status_to_error(robot: FakeRobot) -> None:
    robot.answer(robot.send())
    start = len(robot.diagnostics)

    def error_seen() -> bool:
        for msg in robot.diagnostics.snapshot()[start:]:
            level, message, _ = diagnostic_values(msg, "control loop")
            if level == 2 and "no joint state" in message:
                return True
        return False

    wait_until(error_seen, "an ERROR control loop status", STATE_TIMEOUT_S + DIAGNOSTICS_WAIT_S)
    # A setpoint sent during the silence is kept when states resume, even with a stamp that a
    # live stream would refuse (here: 1 s older than the last): a restarted robot's clock.
    accepted = int(robot.inputs()["setpoints_accepted"])
    robot.client.publish(PoseStamped, f"{CONTROLLER}/target_pose",
                         _pose((0.42, -0.05, 0.5), (0.0, 1.0, 0.0, 0.0)))
    wait_until(lambda: int(robot.inputs()["setpoints_accepted"]) == accepted + 1,
               "the setpoint counted", DIAGNOSTICS_WAIT_S)
    count = len(robot.commands)
    _, state = robot.answer(robot.send(stamp_ms=robot.stamp_ms - 1000))  # answered at once
    assert len(robot.commands) == count + 1
    assert xyz(state.target_pose) == pytest.approx((0.42, -0.05, 0.5), abs=1e-12)


def _loop_values(robot: FakeRobot) -> dict[str, str]:
    return diagnostic_values(robot.diagnostics.snapshot()[-1], "control loop")[2]


def _pose(xyz_m: tuple[float, float, float], xyzw: tuple[float, float, float, float],
          frame: str = "lwr_base_link") -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = xyz_m
    o.x, o.y, o.z, o.w = xyzw
    return msg


def _joints(names: list[str], positions: list[float]) -> JointTrajectory:
    return JointTrajectory(joint_names=names,
                           points=[JointTrajectoryPoint(positions=positions)])


def test_bad_setpoints_are_refused_and_the_target_is_kept(robot: FakeRobot) -> None:
    _, before = robot.answer(robot.send())
    unit = (0.0, 1.0, 0.0, 0.0)
    poses = [
        ("setpoint_not_finite", _pose((math.nan, 0.0, 0.5), unit)),
        ("setpoint_quaternion", _pose((0.4, 0.0, 0.5), (0.0, 0.0, 0.0, 0.0))),
        ("setpoint_quaternion", _pose((0.4, 0.0, 0.5), (0.0, 2.0, 0.0, 0.0))),
        ("setpoint_frame", _pose((0.4, 0.0, 0.5), unit, frame="world")),
        ("setpoint_unreachable", _pose((1.5, 0.0, 0.5), unit)),
    ]
    for kind, msg in poses:
        robot.client.publish(PoseStamped, f"{CONTROLLER}/target_pose", msg)
        robot.expect_refused(kind)
    names, upper = list(JOINT_NAMES), [0.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0]  # A3 beyond 120°
    for kind, msg in [
        ("setpoint_out_of_range", _joints(names, upper)),
        ("setpoint_names", _joints([*names[:6], "x"], [0.0] * 7)),
        ("setpoint_not_finite", _joints(names, [math.nan] + [0.0] * 6)),
        ("setpoint_malformed", _joints(names, [0.0] * 6)),
    ]:
        robot.client.publish(JointTrajectory, f"{CONTROLLER}/target_joints", msg)
        robot.expect_refused(kind)
    _, after = robot.answer(robot.send())
    assert xyz(after.target_pose) == xyz(before.target_pose)  # no refused setpoint took hold
    accepted = int(robot.inputs()["setpoints_accepted"])

    robot.client.publish(PoseStamped, f"{CONTROLLER}/target_pose",
                         _pose((0.4, 0.1, 0.5), unit))
    wait_until(lambda: int(robot.inputs()["setpoints_accepted"]) == accepted + 1,
               "the good setpoint counted", DIAGNOSTICS_WAIT_S)
    _, moved = robot.answer(robot.send())
    assert xyz(moved.target_pose) == pytest.approx((0.4, 0.1, 0.5), abs=1e-12)


def _trajectory(stamp_ms: int, times_s: list[float], positions: list[np.ndarray],
                velocities: list[list[float]] | None = None) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.header.stamp.sec, ms = divmod(stamp_ms, 1000)
    msg.header.stamp.nanosec = ms * 1_000_000
    for i, (t, q) in enumerate(zip(times_s, positions, strict=True)):
        point = JointTrajectoryPoint(positions=[float(v) for v in q],
                                     velocities=velocities[i] if velocities else [])
        point.time_from_start.sec, frac = divmod(round(t * 1e9), 1_000_000_000)
        point.time_from_start.nanosec = frac
        msg.points.append(point)
    return msg


def _path(stamps_ms: list[int], xyzs: list[tuple[float, float, float]],
          frame: str = "lwr_base_link") -> Path:
    msg = Path()
    msg.header.frame_id = frame
    for stamp_ms, p in zip(stamps_ms, xyzs, strict=True):
        pose = _pose(p, (0.0, 1.0, 0.0, 0.0), frame)
        pose.header.stamp.sec, ms = divmod(stamp_ms, 1000)
        pose.header.stamp.nanosec = ms * 1_000_000
        msg.poses.append(pose)
    return msg


def test_a_trajectory_is_sampled_at_each_state_stamp_and_bad_ones_refused(
        robot: FakeRobot) -> None:
    """A two-point trajectory stamped 10 ms ahead: the held pose until its start, then the
    pose of the linear interpolation at each state's stamp, then its last point held. Bad
    trajectories and paths are refused by kind, and the target is kept."""
    from saip_controller.core import RobotModel  # noqa: PLC0415 - the test's own model
    model = RobotModel(urdf_path())
    _, held = robot.answer(robot.send())
    start_ms, d = robot.stamp_ms + 10, np.array([0.2, 0.1, 0.0, -0.2, 0.0, 0.1, 0.0])
    accepted = int(robot.inputs()["setpoints_accepted"])
    robot.client.publish(JointTrajectory, f"{CONTROLLER}/target_joints",
                         _trajectory(start_ms, [0.0, 0.4], [Q0, Q0 + d]))
    wait_until(lambda: int(robot.inputs()["setpoints_accepted"]) == accepted + 1,
               "the trajectory counted", DIAGNOSTICS_WAIT_S)
    _, before = robot.answer(robot.send(stamp_ms=start_ms - 1))
    assert xyz(before.target_pose) == xyz(held.target_pose)
    for offset_ms, share in ((0, 0.0), (100, 0.25), (300, 0.75), (400, 1.0), (900, 1.0)):
        _, state = robot.answer(robot.send(stamp_ms=start_ms + offset_ms))
        H = model.tool_pose(Q0 + share * d)
        assert xyz(state.target_pose) == pytest.approx(tuple(H[:3, 3]), abs=1e-9)
    names = list(JOINT_NAMES)
    fast = np.zeros(7)
    fast[0] = 1.0  # A1 1 rad in 0.1 s: 10 rad/s, its limit is 1.92 rad/s
    for kind, msg in [
        ("setpoint_times", _trajectory(0, [0.2, 0.1], [Q0, Q0])),
        ("setpoint_too_fast", _trajectory(0, [0.0, 0.1], [Q0, Q0 + fast])),
        ("setpoint_too_fast", _trajectory(0, [0.0], [Q0], [[5.0] + [0.0] * 6])),
        ("setpoint_malformed", _trajectory(0, [0.0], [Q0], [[0.0] * 3])),
    ]:
        msg.joint_names = names
        robot.client.publish(JointTrajectory, f"{CONTROLLER}/target_joints", msg)
        robot.expect_refused(kind)
    for kind, path in [
        ("setpoint_times", _path([5, 5], [(0.4, 0.0, 0.5), (0.4, 0.1, 0.5)])),
        ("setpoint_frame", _path([0], [(0.4, 0.0, 0.5)], frame="world")),
        ("setpoint_unreachable", _path([0, 100], [(0.4, 0.0, 0.5), (1.5, 0.0, 0.5)])),
    ]:
        robot.client.publish(Path, f"{CONTROLLER}/target_path", path)
        robot.expect_refused(kind)
    _, last = robot.answer(robot.send())
    assert xyz(last.target_pose) == pytest.approx(tuple(model.tool_pose(Q0 + d)[:3, 3]),
                                                  abs=1e-9)
    # a path with relative stamps (the first zero) starts at the next state
    accepted = int(robot.inputs()["setpoints_accepted"])
    robot.client.publish(Path, f"{CONTROLLER}/target_path",
                         _path([0, 200], [(0.4, 0.0, 0.5), (0.4, 0.2, 0.5)]))
    wait_until(lambda: int(robot.inputs()["setpoints_accepted"]) == accepted + 1,
               "the path counted", DIAGNOSTICS_WAIT_S)
    t0 = robot.stamp_ms + 1
    for offset_ms, y in ((0, 0.0), (100, 0.1), (250, 0.2)):
        _, state = robot.answer(robot.send(stamp_ms=t0 + offset_ms))
        assert xyz(state.target_pose) == pytest.approx((0.4, y, 0.5), abs=1e-9)


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("e_max", "high", "type"),
        ("e_max", 0.0, "must be > 0"),
        ("p_max", -1.0, "must be > 0"),
        ("e_max", math.nan, "finite"),
        ("e_max", 1e6, "must be <= 100"),
        ("p_max", 1e9, "must be <= 2000"),
        ("stiffness_translational", [1e7, 800.0, 800.0], "must be <= 1000000"),
        ("stiffness_translational", [-800.0, 800.0, 800.0], "must be >= 0"),
        ("stiffness_coupling", [200.0, 0.0, 0.0], "not positive semidefinite"),
        ("tank_energy_initial", [2.0] * 6, "7"),
        ("control_period", 0.002, "read-only"),
    ],
)
def test_bad_parameters_are_refused_with_their_reason_and_counted(
    robot: FakeRobot, name: str, value: object, reason: str,
) -> None:
    before = robot.client.get_parameter(CONTROLLER, name)
    (result,) = robot.client.set_parameters(CONTROLLER, **{name: value})
    assert not result.successful and reason in result.reason, result.reason
    assert robot.client.get_parameter(CONTROLLER, name) == before
    robot.expect_refused("parameter")
    _, state = robot.answer(robot.send())
    assert state.e_max == 5.0 and state.p_max == 5.0  # nothing changed
