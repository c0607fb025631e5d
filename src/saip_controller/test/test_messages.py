"""What the controller node refuses before anything reaches the math core, and why; what
~/state reports."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from saip_controller.core import (
    RobotModel,
    SaipController,
    SaipParameters,
    SaipTarget,
    apply_changes,
)
from saip_controller.messages import (
    JointOrder,
    RejectedInputError,
    check_reachable,
    fill_state,
    homogeneous_to_pose,
    joint_reference,
    joint_state_arrays,
    pose_to_homogeneous,
)
from saip_msgs.msg import SaipState

NAMES = ("a", "b", "c")
LOWER, UPPER = np.full(3, -2.0), np.full(3, 2.0)  # joint ranges of the tests' 3-joint arm


def state(names: list[str], position: list[float], velocity: list[float]) -> JointState:
    return JointState(name=names, position=position, velocity=velocity)


def test_joint_states_are_matched_by_name_not_position() -> None:
    q, qd = joint_state_arrays(state(["c", "a", "b"], [3.0, 1.0, 2.0], [0.3, 0.1, 0.2]),
                               JointOrder(NAMES))
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(qd, [0.1, 0.2, 0.3])


@pytest.mark.parametrize(
    ("msg", "kind"),
    [
        (state(["a", "b", "c"], [0.0, 0.0], [0.0, 0.0, 0.0]), "state_malformed"),
        (state(["a", "b", "x"], [0.0] * 3, [0.0] * 3), "state_names"),
        (state(["a", "a", "b"], [0.0] * 3, [0.0] * 3), "state_names"),
        (state(["a", "b"], [0.0] * 2, [0.0] * 2), "state_names"),
        (state(["a", "b", "c"], [0.0, math.nan, 0.0], [0.0] * 3), "state_not_finite"),
        (state(["a", "b", "c"], [0.0] * 3, [0.0, 0.0, math.inf]), "state_not_finite"),
    ],
)
def test_bad_joint_states_are_refused_by_kind(msg: JointState, kind: str) -> None:
    with pytest.raises(RejectedInputError) as info:
        joint_state_arrays(msg, JointOrder(NAMES))
    assert info.value.kind == kind


def pose(xyz: tuple[float, float, float], xyzw: tuple[float, float, float, float]) -> Pose:
    p = Pose()
    p.position.x, p.position.y, p.position.z = xyz
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = xyzw
    return p


def test_a_pose_round_trips_through_the_homogeneous_matrix() -> None:
    s = math.sqrt(0.5)
    H = pose_to_homogeneous(pose((0.1, -0.2, 0.3), (0.0, s, 0.0, s)))
    np.testing.assert_allclose(H[:3, :3] @ H[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(H[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # z turned onto x
    back = Pose()
    homogeneous_to_pose(H, back)
    np.testing.assert_allclose(pose_to_homogeneous(back), H, atol=1e-12)


def test_a_nearly_unit_quaternion_is_normalised() -> None:
    H = pose_to_homogeneous(pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0005)))
    np.testing.assert_allclose(H[:3, :3], np.eye(3), atol=1e-12)


@pytest.mark.parametrize(
    ("p", "kind"),
    [
        (pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)), "setpoint_quaternion"),
        (pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0)), "setpoint_quaternion"),
        (pose((math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)), "setpoint_not_finite"),
        (pose((0.0, 0.0, 0.0), (math.inf, 0.0, 0.0, 1.0)), "setpoint_not_finite"),
    ],
)
def test_bad_poses_are_refused_by_kind(p: Pose, kind: str) -> None:
    with pytest.raises(RejectedInputError) as info:
        pose_to_homogeneous(p)
    assert info.value.kind == kind


def trajectory(names: list[str], **point: list[float]) -> JointTrajectory:
    return JointTrajectory(joint_names=names, points=[JointTrajectoryPoint(**point)])


def test_a_joint_reference_is_reordered_and_missing_derivatives_are_zero() -> None:
    ref = joint_reference(trajectory(["b", "c", "a"], positions=[2.0, 3.0, 1.0],
                                     velocities=[0.2, 0.3, 0.1]), JointOrder(NAMES),
                          np.full(3, -5.0), np.full(3, 5.0))
    np.testing.assert_array_equal(ref.r, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(ref.rd, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(ref.rdd, [0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("msg", "kind"),
    [
        (JointTrajectory(joint_names=list(NAMES)), "setpoint_malformed"),
        (trajectory(list(NAMES), positions=[0.0, 0.0]), "setpoint_malformed"),
        (trajectory(list(NAMES), positions=[0.0] * 3, velocities=[0.0]), "setpoint_malformed"),
        (trajectory(["a", "b", "z"], positions=[0.0] * 3), "setpoint_names"),
        (trajectory(list(NAMES), positions=[0.0, math.nan, 0.0]), "setpoint_not_finite"),
        (trajectory(list(NAMES), positions=[0.0, 2.1, 0.0]), "setpoint_out_of_range"),
        (trajectory(list(NAMES), positions=[-2.5, 0.0, 0.0]), "setpoint_out_of_range"),
    ],
)
def test_bad_joint_references_are_refused_by_kind(msg: JointTrajectory, kind: str) -> None:
    with pytest.raises(RejectedInputError) as info:
        joint_reference(msg, JointOrder(NAMES), LOWER, UPPER)
    assert info.value.kind == kind


def test_a_joint_reference_at_the_range_limits_is_taken() -> None:
    ref = joint_reference(trajectory(list(NAMES), positions=[-2.0, 0.0, 2.0]),
                          JointOrder(NAMES), LOWER, UPPER)
    np.testing.assert_array_equal(ref.r, [-2.0, 0.0, 2.0])


def test_a_pose_beyond_the_reach_sphere_is_refused_and_one_on_it_is_taken() -> None:
    centre, radius = np.array([0.0, 0.0, 0.3]), 0.8
    on = np.eye(4)
    on[:3, 3] = centre + np.array([0.0, radius, 0.0])
    check_reachable(on, centre, radius)
    beyond = on.copy()
    beyond[1, 3] += 1e-3
    with pytest.raises(RejectedInputError) as info:
        check_reachable(beyond, centre, radius)
    assert info.value.kind == "setpoint_unreachable" and "0.801 m" in str(info.value)


def test_the_state_message_reports_what_was_sent(robot_model: RobotModel) -> None:
    """~/state carries every figure of the step under the same name, and its power is the
    one of the active torque sent: (tau_applied − tau_gravity) · q̇, here with the power clamp
    acting on a stiff spring whose torque the limits clipped (issue #16)."""
    params = apply_changes(SaipParameters(), {
        "stiffness_translational": (1e5,) * 3, "stiffness_rotational": (1e4,) * 3,
        "e_max": 100.0, "gravity_compensation": "controller"})
    q = np.array([0.3, 0.5, -0.2, 1.2, 0.1, -0.6, 0.2])
    qd = np.array([1.0, -1.0, 0.8, -0.8, 1.0, 1.0, -1.0])
    target = SaipTarget(robot_model.compute(q + 0.3, np.zeros(7)).H_t0)
    out = SaipController(robot_model, params).step(q, qd, target, 1e-3)
    # the case is exercised: β held the asked power at P_max, the limits raised it again
    assert out.damping_scale > 1.0 and out.torque_saturated.any() and out.power_scale < 1.0
    msg = SaipState()
    fill_state(msg, out, params.e_max, params.p_max)
    for name, value in out._asdict().items():
        if hasattr(msg, name) and np.ndim(value) <= 1:  # figures and joint arrays; not poses
            np.testing.assert_array_equal(np.asarray(getattr(msg, name)), value, err_msg=name)
    sent = np.array(msg.tau_applied) - np.array(msg.tau_gravity)
    assert msg.power_manipulator == pytest.approx(float(sent @ qd), abs=1e-9)
    assert msg.power_manipulator == pytest.approx(params.p_max)
    assert msg.power_manipulator_desired == pytest.approx(params.p_max)
