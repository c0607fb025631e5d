"""What the controller node refuses before anything reaches the math core, and why; what
~/state reports."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from cdr_reference import outside, reference_message
from conftest import random_configuration
from geometry_msgs.msg import Pose
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from saip_common.cdr import StampedEncoder
from saip_common.joint_order import JointOrder
from saip_controller.core import (
    RobotModel,
    SaipController,
    SaipOutput,
    SaipParameters,
    SaipTarget,
    apply_changes,
)
from saip_controller.core.robot_model import JointLimits
from saip_controller.messages import (
    RejectedInputError,
    check_reachable,
    homogeneous_to_pose,
    joint_state_arrays,
    joint_trajectory_plan,
    pose_to_homogeneous,
    pose_values,
    state_values,
)
from saip_msgs.msg import SaipState

NAMES = ("a", "b", "c")
LOWER, UPPER = np.full(3, -2.0), np.full(3, 2.0)  # joint ranges of the tests' 3-joint arm
LIMITS = JointLimits(LOWER, UPPER, np.full(3, 1.0), np.full(3, 10.0))  # [rad/s], [N·m]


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


def test_a_trajectory_is_reordered_and_missing_derivatives_stay_missing() -> None:
    msg = trajectory(["b", "c", "a"], positions=[2.0, 0.3, 1.0], velocities=[0.2, 0.3, 0.1])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 5
    plan = joint_trajectory_plan(msg, JointOrder(NAMES), LIMITS)
    assert plan.start_ns == 3_000_000_005
    np.testing.assert_array_equal(plan.positions[0], [1.0, 2.0, 0.3])
    np.testing.assert_array_equal(plan.velocities[0], [0.1, 0.2, 0.3])
    assert plan.accelerations == (None,)


def stamped(msg: JointTrajectory, sec: int) -> JointTrajectory:
    msg.header.stamp.sec = sec
    return msg


def two_points(**second: list[float]) -> JointTrajectory:
    msg = trajectory(list(NAMES), positions=[0.0] * 3)
    msg.points.append(JointTrajectoryPoint(**second))
    return msg


@pytest.mark.parametrize(
    ("msg", "kind"),
    [
        (JointTrajectory(joint_names=list(NAMES)), "setpoint_malformed"),
        (stamped(trajectory(list(NAMES), positions=[0.0] * 3), -1), "setpoint_malformed"),
        (trajectory(list(NAMES), positions=[0.0, 0.0]), "setpoint_malformed"),
        (trajectory(list(NAMES), positions=[0.0] * 3, velocities=[0.0]), "setpoint_malformed"),
        (trajectory(["a", "b", "z"], positions=[0.0] * 3), "setpoint_names"),
        (trajectory(list(NAMES), positions=[0.0, math.nan, 0.0]), "setpoint_not_finite"),
        (trajectory(list(NAMES), positions=[0.0, 2.1, 0.0]), "setpoint_out_of_range"),
        (trajectory(list(NAMES), positions=[-2.5, 0.0, 0.0]), "setpoint_out_of_range"),
        (trajectory(list(NAMES), positions=[0.0] * 3, velocities=[0.0, 1.5, 0.0]),
         "setpoint_too_fast"),
        (two_points(positions=[0.1] * 3), "setpoint_times"),  # both at time 0
        (two_points(positions=[0.1] * 3, accelerations=[0.0] * 2,
                    time_from_start=Duration(sec=1)), "setpoint_malformed"),
    ],
)
def test_bad_joint_trajectories_are_refused_by_kind(msg: JointTrajectory, kind: str) -> None:
    with pytest.raises(RejectedInputError) as info:
        joint_trajectory_plan(msg, JointOrder(NAMES), LIMITS)
    assert info.value.kind == kind


def test_a_joint_reference_at_the_range_limits_is_taken() -> None:
    plan = joint_trajectory_plan(trajectory(list(NAMES), positions=[-2.0, 0.0, 2.0]),
                                 JointOrder(NAMES), LIMITS)
    np.testing.assert_array_equal(plan.positions[0], [-2.0, 0.0, 2.0])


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


def state_bytes(model: RobotModel, out: SaipOutput, H_d0: np.ndarray, compute_time: float
                ) -> bytes:
    """~/state as the node publishes it, stamped (12, 345)."""
    fields = {**state_values(out), "target_pose": pose_values(H_d0),
              "compute_time": compute_time}
    return StampedEncoder(SaipState, model.joint_names, "base").encode(12, 345, fields)


def filled_state(model: RobotModel, out: SaipOutput, params: SaipParameters, H_d0: np.ndarray,
                 compute_time: float) -> SaipState:
    """The oracle: the rclpy message as the node filled it before ~/state went raw (the
    former ``fill_state``, field by field through rclpy's setters), stamped (12, 345)."""
    msg = SaipState(name=list(model.joint_names))
    msg.header.frame_id = "base"
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.e_max, msg.p_max = params.e_max, params.p_max
    msg.energy_kinetic = out.energy_kinetic
    msg.energy_potential = out.energy_potential
    msg.energy_potential_initial = out.energy_potential_initial
    msg.energy_total = out.energy_total
    msg.stiffness_scale = out.stiffness_scale
    msg.feedforward_scale = out.feedforward_scale
    msg.damping_scale = out.damping_scale
    msg.power_scale = out.power_scale
    msg.power_manipulator = out.power_manipulator
    msg.power_manipulator_desired = out.power_manipulator_desired
    msg.power_gravity = out.power_gravity
    msg.tank_energy = out.tank_energy.tolist()
    msg.tank_depleted = out.tank_depleted.tolist()
    msg.tau_desired = out.tau_desired.tolist()
    msg.tau_tank = out.tau_tank.tolist()
    msg.tau_applied = out.tau_applied.tolist()
    msg.tau_gravity = out.tau_gravity.tolist()
    msg.torque_saturated = out.torque_saturated.tolist()
    msg.position_error = out.error_translational
    msg.orientation_error = out.error_rotational
    homogeneous_to_pose(out.tool_pose, msg.tool_pose)
    homogeneous_to_pose(H_d0, msg.target_pose)
    w = msg.spring_wrench
    R = out.tool_pose[:3, :3]
    m, f = R @ out.spring_wrench_tool[:3], R @ out.spring_wrench_tool[3:]
    w.torque.x, w.torque.y, w.torque.z = (float(v) for v in m)
    w.force.x, w.force.y, w.force.z = (float(v) for v in f)
    msg.compute_time = compute_time
    return msg


STIFF = {"stiffness_translational": (1e5,) * 3, "stiffness_rotational": (1e4,) * 3,
         "e_max": 100.0, "gravity_compensation": "controller"}


# A stiff spring on small tanks: torques saturate and tanks run dry.
DRAINING = {**STIFF, "tank_energy_initial": (0.1,) * 7}


def test_state_bytes_are_the_message_fill_state_built(robot_model: RobotModel,
                                                      rng: np.random.Generator) -> None:
    """Over random steps of the real core: the bytes are rclpy's serialization of the oracle's
    message outside the padding (no slack), and rclpy reads them back as that message, bit for
    bit (`reference_message` re-encodes every field)."""
    seen = np.zeros(2, dtype=int)  # steps with a depleted tank, with a saturated torque
    for changes in ({}, DRAINING):
        params = apply_changes(SaipParameters(), changes)
        controller = SaipController(robot_model, params)
        q = random_configuration(rng, robot_model)
        for step in range(150):
            if step % 25 == 0:  # a new target now and then
                target = SaipTarget(robot_model.compute(random_configuration(rng, robot_model),
                                                        np.zeros(7)).H_t0)
            qd = rng.uniform(-2.0, 2.0, 7)
            q = np.clip(q + 1e-3 * qd, 0.9 * robot_model.limits.position_lower,
                        0.9 * robot_model.limits.position_upper)
            out = controller.step(q, qd, target, 1e-3)
            seen += (out.tank_depleted.any(), out.torque_saturated.any())
            compute_time = float(rng.uniform(0.0, 1e-3))
            oracle = filled_state(robot_model, out, params, target.H_d0, compute_time)
            mine = state_bytes(robot_model, out, target.H_d0, compute_time)
            ref, pads = reference_message(oracle)
            theirs = serialize_message(oracle)
            where = f"{changes or 'defaults'}, step {step}"
            assert mine == ref and outside(theirs, pads, len(ref)) == ref, where
            assert reference_message(deserialize_message(mine, SaipState))[0] == ref, where
    assert seen.all(), f"steps with a depleted tank, a saturated torque: {seen}"


def test_the_state_message_reports_what_was_sent(robot_model: RobotModel) -> None:
    """~/state carries every figure of the step under the same name, and its power is the
    one of the active torque sent: (tau_applied − tau_gravity) · q̇, here with the power clamp
    acting on a stiff spring whose torque the limits clipped (issue #16)."""
    params = apply_changes(SaipParameters(), STIFF)
    q = np.array([0.3, 0.5, -0.2, 1.2, 0.1, -0.6, 0.2])
    qd = np.array([1.0, -1.0, 0.8, -0.8, 1.0, 1.0, -1.0])
    target = SaipTarget(robot_model.compute(q + 0.3, np.zeros(7)).H_t0)
    out = SaipController(robot_model, params).step(q, qd, target, 1e-3)
    # the case is exercised: β held the asked power at P_max, the limits raised it again
    assert out.damping_scale > 1.0 and out.torque_saturated.any() and out.power_scale < 1.0
    msg = deserialize_message(state_bytes(robot_model, out, target.H_d0, 2e-4),
                              SaipState)
    assert isinstance(msg, SaipState) and msg.compute_time == 2e-4
    # every figure and joint array under its own name; the rest by name below, or not sent
    renamed = {"error_translational": "position_error", "error_rotational": "orientation_error"}
    # not in ~/state: the dissipation count; the tool-frame wrench goes as spring_wrench (below)
    not_sent = {"tank_dissipated", "spring_wrench_tool"}
    for name, value in out._asdict().items():
        if name in not_sent or np.ndim(value) > 1:  # poses: below
            continue
        field = renamed.get(name, name)
        assert hasattr(msg, field), f"SaipOutput.{name} is not in ~/state"
        np.testing.assert_array_equal(np.asarray(getattr(msg, field)), value, err_msg=name)
    np.testing.assert_allclose(pose_to_homogeneous(msg.tool_pose), out.tool_pose, atol=1e-12)
    np.testing.assert_allclose(pose_to_homogeneous(msg.target_pose), target.H_d0, atol=1e-12)
    w = msg.spring_wrench
    wrench = np.array([w.torque.x, w.torque.y, w.torque.z, w.force.x, w.force.y, w.force.z])
    R = out.tool_pose[:3, :3]
    np.testing.assert_allclose(wrench, np.concatenate([R @ out.spring_wrench_tool[:3],
                                                       R @ out.spring_wrench_tool[3:]]))
    sent = np.array(msg.tau_applied) - np.array(msg.tau_gravity)
    assert msg.power_manipulator == pytest.approx(float(sent @ qd), abs=1e-9)
    assert msg.power_manipulator == pytest.approx(params.p_max)
    assert msg.power_manipulator_desired == pytest.approx(params.p_max)
