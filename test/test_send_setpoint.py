"""`ros2 run saip_tools send_pose` and `send_joints` against the running loop (lockstep), through
the embedded environment's `ros2` stand-in: each setpoint is confirmed by the controller's
``~/state``, a refusal comes back with the controller's reason, bad numbers never leave."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from lwr_description import urdf_path
from saip_controller.core import RobotModel
from saip_controller.messages import pose_values
from saip_experiments.processes import wait_until
from saip_experiments.system import sleep_sim
from support.e2e import System, assert_torques_safe, diagnostic_values, quat, running_system, xyz
from support.rosproc import PYTHON_M, run_command

START = (0.3, 0.2, 0.0, 1.6, 0.0, -1.0, 0.0)  # [rad], away from the sim's start pose


@pytest.fixture(scope="module")
def system(tmp_path_factory: pytest.TempPathFactory) -> Iterator[System]:
    with running_system(tmp_path_factory.mktemp("send_setpoint")) as running:
        yield running
        assert_torques_safe(running.commands.snapshot())


def shown_target(system: System, xyz_wanted: tuple[float, ...]) -> object:
    """The target pose of the test's own ~/state once it shows xyz_wanted (it may trail the
    tool's view by the messages in flight)."""
    def shown() -> object | None:
        target = system.states.snapshot()[-1].target_pose
        return target if xyz(target) == pytest.approx(xyz_wanted, abs=1e-9) else None
    return wait_until(shown, f"~/state showing the target {xyz_wanted}", 30.0)


def ros2_run(tool: str, *args: str) -> tuple[int, str, str]:
    result = run_command([*PYTHON_M, "tools.ros2", "run", "saip_tools", tool, *args],
                         timeout_s=120.0)
    return result.returncode, result.stdout, result.stderr


def test_send_pose_keeps_the_tool_orientation_and_returns_once_taken(system: System) -> None:
    before = system.states.snapshot()[-1].tool_pose
    target = (round(xyz(before)[0] + 0.03, 3), round(xyz(before)[1] - 0.02, 3),
              round(xyz(before)[2], 3))
    code, out, err = ros2_run("send_pose", *(str(v) for v in target))
    assert code == 0, err
    assert out.startswith(f"target pose taken: xyz {target} m"), out
    shown = shown_target(system, target)
    assert quat(shown) == pytest.approx(quat(before), abs=1e-6)


def test_send_pose_scales_the_quaternion_given(system: System) -> None:
    # 1 cm above the tool: the target is then told apart from the one before it by its
    # position (the tool may sit on that one to the rounding, and then the old target, with
    # its old orientation, would be taken for the new one)
    x, y, z = xyz(system.states.snapshot()[-1].tool_pose)
    p = (round(x, 3), round(y, 3), round(z + 0.01, 3))
    code, out, err = ros2_run("send_pose", *(str(v) for v in p), "--quat", "0", "2", "0", "0")
    assert code == 0, err
    assert "quat xyzw (0, 1, 0, 0)" in out, out
    assert quat(shown_target(system, p)) == pytest.approx((0, 1, 0, 0), abs=1e-9)


def test_an_unreachable_pose_is_refused_with_the_controllers_reason(system: System) -> None:
    target_before = xyz(system.states.snapshot()[-1].target_pose)
    code, _out, err = ros2_run("send_pose", "3.0", "0.0", "0.5", "--timeout", "20")
    assert code == 1
    assert "refused (setpoint_unreachable)" in err, err
    assert xyz(system.states.snapshot()[-1].target_pose) == target_before


def test_send_joints_sends_a_trajectory_that_moves_the_target(system: System) -> None:
    goal = pose_values(RobotModel(urdf_path()).compute(np.array(START), np.zeros(len(START))).H_t0)
    target_before = xyz(system.states.snapshot()[-1].target_pose)
    assert math.dist(target_before, goal[:3]) > 0.05  # whatever the tests before it did
    code, out, err = ros2_run("send_joints", *(str(v) for v in START), "--time", "0.5")
    assert code == 0, err
    assert out.startswith(f"joint target taken: {START} rad in 0.5 s"), out
    # Once the trajectory has ended, its last point is the target (the test's own ~/state
    # may trail the tool's view by more than the 0.5 s trajectory: a loaded CI run).

    def at_goal() -> bool:
        shown = system.states.snapshot()[-1].target_pose
        return (*xyz(shown), *quat(shown)) == pytest.approx(goal, abs=1e-6)

    wait_until(at_goal, "~/state showing the joint goal's pose as the target", 60.0)
    sleep_sim(system.states, 0.5)
    assert at_goal()  # and it stays there


def setpoints_received(system: System) -> int:
    """The controller's count of setpoint messages, from a report made after this call."""
    reports = len(system.diagnostics)
    wait_until(lambda: len(system.diagnostics) > reports + 1, "a fresh /diagnostics", 30.0)
    return int(diagnostic_values(system.diagnostics.snapshot()[-1], "inputs")[2][
        "setpoints_received"])


@pytest.mark.parametrize(("tool", "args", "reason"), [
    ("send_pose", ["0.4", "nan", "0.5"], "'nan' is not finite"),
    ("send_pose", ["0.4", "0.0"], "the following arguments are required"),
    ("send_pose", ["0.4", "0.0", "0.5", "--quat", "0", "0", "0", "0"], "has no direction"),
    ("send_joints", ["0"] * 6, "the following arguments are required"),
    ("send_joints", ["0"] * 7 + ["--time", "-1"], "must be > 0"),
])
def test_bad_numbers_are_refused_before_anything_is_sent(
        system: System, tool: str, args: list[str], reason: str) -> None:
    before = setpoints_received(system)
    code, _out, err = ros2_run(tool, *args)
    assert code == 2 and reason in err, (code, err)  # argparse's exit status, as a bad option
    assert setpoints_received(system) == before
