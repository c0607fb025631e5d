"""Messages to arrays and back, with the input checks the controller node applies.

Everything that comes from the wire is checked here before it can reach the math core; a
refused message raises `RejectedInputError` with a short reason the node counts and logs. Joint
arrays are matched by name, never by position.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose
from nav_msgs.msg import Path
from rclpy.duration import Duration as RclpyDuration
from rclpy.time import Time as RclpyTime
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from lwr_description import BASE_FRAME
from saip_common.cdr import Field, JointStateView
from saip_common.joint_order import JointNamesError, JointOrder
from saip_common.values import all_finite
from saip_controller.core import JointLimits, SaipOutput
from saip_controller.core.trajectory import (
    JointTrajectoryPlan,
    PoseTrajectoryPlan,
    TrajectoryError,
)

# A quaternion farther than this from unit length is refused rather than normalised.
QUATERNION_NORM_TOLERANCE = 1e-3


class RejectedInputError(ValueError):
    """A message the controller refuses; ``kind`` is the diagnostics counter it goes to."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def joint_index(order: JointOrder, names: Sequence[str], kind: str) -> np.ndarray | None:
    """`JointOrder.index`, a mismatch refused as ``kind``."""
    try:
        return order.index(names)
    except JointNamesError as exc:
        raise RejectedInputError(kind, str(exc)) from None


def joint_state_arrays(msg: JointState | JointStateView, order: JointOrder
                       ) -> tuple[np.ndarray, np.ndarray]:
    """q [rad] and q̇ [rad/s] in model order; refuses wrong sizes, names or non-finite values."""
    n = len(msg.name)
    if len(msg.position) != n or len(msg.velocity) != n:
        raise RejectedInputError(
            "state_malformed",
            f"{n} names but {len(msg.position)} positions, {len(msg.velocity)} velocities",
        )
    index = joint_index(order, msg.name, "state_names")
    q = np.asarray(msg.position, dtype=float)
    qd = np.asarray(msg.velocity, dtype=float)
    if index is not None:
        q, qd = q[index], qd[index]
    if not (all_finite(q) and all_finite(qd)):
        raise RejectedInputError("state_not_finite", "position or velocity is not finite")
    return q, qd


def pose_to_homogeneous(pose: Pose) -> np.ndarray:
    """H (4, 4) of a pose; refuses non-finite values and a quaternion that is not unit."""
    p, o = pose.position, pose.orientation
    values = (p.x, p.y, p.z, o.x, o.y, o.z, o.w)
    if not all(math.isfinite(v) for v in values):
        raise RejectedInputError("setpoint_not_finite", "pose has a non-finite value")
    norm = math.sqrt(o.x * o.x + o.y * o.y + o.z * o.z + o.w * o.w)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise RejectedInputError("setpoint_quaternion", f"quaternion norm {norm:.6g} is not 1")
    H = np.eye(4)
    H[:3, :3] = pin.Quaternion(o.w / norm, o.x / norm, o.y / norm, o.z / norm).matrix()
    H[:3, 3] = (p.x, p.y, p.z)
    return H


def check_reachable(H: np.ndarray, centre: np.ndarray, radius: float) -> None:
    """Refuse a pose whose origin lies outside the arm's reach: no configuration attains it,
    and the spring would only stretch the arm into its singular, straight configuration."""
    distance = float(np.linalg.norm(H[:3, 3] - centre))
    if distance > radius:
        raise RejectedInputError(
            "setpoint_unreachable",
            f"position {distance:.3f} m from the shoulder, the reach is {radius:.3f} m",
        )


def pose_values(H: np.ndarray) -> tuple[float, float, float, float, float, float, float]:
    """(x, y, z, qx, qy, qz, qw) of H (4, 4), the quaternion normalised: a Pose's fields in
    their order.

    Through ``SE3ToXYZQUAT``: ``pin.Quaternion(R)`` from a rotation matrix leaks 80 bytes a
    call in Pinocchio 4.1 (found by the 10-minute soak of ``make bench``: 75 MB in 10 min at
    two calls per cycle).
    """
    x, y, z, qx, qy, qz, qw = pin.SE3ToXYZQUAT(pin.SE3(H)).tolist()
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return x, y, z, qx / norm, qy / norm, qz / norm, qw / norm


def homogeneous_to_pose(H: np.ndarray, pose: Pose) -> None:
    """Write H (4, 4) into a Pose message in place (`pose_values`)."""
    p, o = pose.position, pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose_values(H)


def _duration_s(d: Duration) -> float:
    return RclpyDuration.from_msg(d).nanoseconds * 1e-9


def _stamp_ns(t: Time) -> int:
    """A setpoint's stamp [ns]; one before the epoch is refused (rclpy's Time has none)."""
    try:
        return RclpyTime.from_msg(t).nanoseconds
    except ValueError as exc:
        raise RejectedInputError("setpoint_malformed",
                                 f"stamp {t.sec} s {t.nanosec} ns: {exc}") from None


def joint_trajectory_plan(msg: JointTrajectory, order: JointOrder, limits: JointLimits
                          ) -> JointTrajectoryPlan:
    """A trajectory's points in model order, validated (`JointTrajectoryPlan.build`: lengths,
    finite values, increasing times, the URDF's position range and velocity limits)."""
    if not msg.points:
        raise RejectedInputError("setpoint_malformed", "trajectory has no points")
    index = joint_index(order, msg.joint_names, "setpoint_names")
    n = len(msg.joint_names)

    def ordered(values: Sequence[float], label: str, i: int) -> np.ndarray | list[float]:
        if len(values) == 0:
            return []
        if len(values) != n:
            raise RejectedInputError("setpoint_malformed",
                                     f"point {i}: {len(values)} {label} for {n} joints")
        a = np.asarray(values, dtype=float)
        return a if index is None else a[index]

    points = msg.points
    try:
        return JointTrajectoryPlan.build(
            _stamp_ns(msg.header.stamp), [_duration_s(pt.time_from_start) for pt in points],
            [ordered(pt.positions, "positions", i) if len(pt.positions) else []
             for i, pt in enumerate(points)],
            [ordered(pt.velocities, "velocities", i) for i, pt in enumerate(points)],
            [ordered(pt.accelerations, "accelerations", i) for i, pt in enumerate(points)],
            limits)
    except TrajectoryError as exc:
        raise RejectedInputError(exc.kind, str(exc)) from exc


def pose_trajectory_plan(msg: Path, centre: np.ndarray, radius: float) -> PoseTrajectoryPlan:
    """A nav_msgs/Path as a pose trajectory: each pose's stamp is when the tool is to be
    there; all stamps relative to the first state after arrival when the first is zero.
    Every pose is checked as a single pose setpoint (frame, finite, unit quaternion,
    reach)."""
    if not msg.poses:
        raise RejectedInputError("setpoint_malformed", "path has no poses")
    frames = {msg.header.frame_id, *(ps.header.frame_id for ps in msg.poses)}
    if frames - {"", BASE_FRAME}:
        raise RejectedInputError("setpoint_frame",
                                 f"frames {sorted(frames)} are not {BASE_FRAME!r}")
    stamps = [_stamp_ns(ps.header.stamp) for ps in msg.poses]
    start = stamps[0]
    poses = []
    for ps in msg.poses:
        H = pose_to_homogeneous(ps.pose)
        check_reachable(H, centre, radius)
        poses.append(H)
    try:
        return PoseTrajectoryPlan.build(start, [(s - start) * 1e-9 for s in stamps], poses)
    except TrajectoryError as exc:
        raise RejectedInputError(exc.kind, str(exc)) from exc


def state_values(out: SaipOutput) -> dict[str, Field]:
    """One step's fields of ~/state (saip_msgs/SaipState, SI units) by name, for
    `saip_common.cdr.StampedEncoder`: all but header and name (fixed), target_pose
    (converted once per target) and compute_time (known after the step), which the node adds.
    Nested messages are flat, in their fields' order."""
    # The core reports the spring wrench [m; f] in tool coordinates; the message is in the base.
    R = out.tool_pose[:3, :3]
    m, f = R @ out.spring_wrench_tool[:3], R @ out.spring_wrench_tool[3:]
    return {
        "e_max": out.e_max,
        "p_max": out.p_max,
        "energy_kinetic": out.energy_kinetic,
        "energy_potential": out.energy_potential,
        "energy_potential_initial": out.energy_potential_initial,
        "energy_total": out.energy_total,
        "stiffness_scale": out.stiffness_scale,
        "feedforward_scale": out.feedforward_scale,
        "damping_scale": out.damping_scale,
        "power_scale": out.power_scale,
        "power_manipulator": out.power_manipulator,
        "power_manipulator_desired": out.power_manipulator_desired,
        "power_gravity": out.power_gravity,
        "tank_energy": out.tank_energy.tolist(),
        "tank_depleted": out.tank_depleted.tolist(),
        "tau_desired": out.tau_desired.tolist(),
        "tau_tank": out.tau_tank.tolist(),
        "tau_applied": out.tau_applied.tolist(),
        "tau_gravity": out.tau_gravity.tolist(),
        "torque_saturated": out.torque_saturated.tolist(),
        "tool_pose": pose_values(out.tool_pose),
        "position_error": out.error_translational,
        "orientation_error": out.error_rotational,
        "spring_wrench": (*f.tolist(), *m.tolist()),  # a Wrench: force, then torque
    }
