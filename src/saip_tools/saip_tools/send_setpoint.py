"""Send one setpoint to the controller from a shell: ``ros2 run saip_tools send_pose`` and
``ros2 run saip_tools send_joints``.

Why tools and not ``ros2 topic pub``: a setpoint typed as a YAML message is easy to get wrong,
and a sample published before the controller's reader has matched the writer is lost unseen
(discovery is asymmetric). These take numbers with their units, refuse what the controller
would refuse before sending it, and wait until the controller's ``~/state`` shows the new
target; a refusal the controller logs (``/rosout``) is printed with its reason. Exit status:
0 taken, 1 refused or not seen, 2 bad arguments.

    ros2 run saip_tools send_pose 0.45 -0.2 0.45                 # keep the tool's orientation
    ros2 run saip_tools send_pose 0.45 -0.2 0.45 --quat 0 1 0 0  # x y z w
    ros2 run saip_tools send_joints 0 0.3 0 1.6 0 -1.2 0 --time 4
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence

import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.utilities import remove_ros_args
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from lwr_description import BASE_FRAME, JOINT_NAMES
from saip_common import values
from saip_common.hot_loop import SETPOINT_QOS
from saip_msgs.msg import SaipState

CONTROLLER = "/saip_controller"
RESEND_S = 0.5  # a pose is resent until it shows (idempotent); a trajectory is sent once
# Discovery is asymmetric: the writer may see the controller's reader before that reader has
# matched the writer, and a sample sent in between is lost. A trajectory is sent this long
# after the match (a pose is resent instead).
SETTLE_S = 0.5
POSITION_TOLERANCE_M = 1e-9  # the target shown in ~/state is the one sent, to rounding


class SetpointError(RuntimeError):
    """The setpoint was not taken; the message says why."""


class Sender:
    """A node that sends setpoints to one controller and watches whether it takes them."""

    def __init__(self, controller: str = CONTROLLER) -> None:
        self.controller = controller.rstrip("/")
        self.node = Node("send_setpoint")
        self._states: deque[SaipState] = deque(maxlen=1)  # the newest ~/state
        self._refusals: list[str] = []
        self.node.create_subscription(SaipState, f"{self.controller}/state", self._on_state,
                                      qos_profile_sensor_data)
        name = self.controller.rsplit("/", 1)[-1]
        self.node.create_subscription(  # volatile: only what is logged from now on
            Log, "/rosout", lambda log: self._on_log(name, log),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def _on_state(self, state: SaipState) -> None:  # rclpy cannot inspect deque.append
        self._states.append(state)

    def _on_log(self, name: str, log: Log) -> None:
        if log.name == name and log.msg.startswith("refused (setpoint"):
            self._refusals.append(log.msg)

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not done():
            if self._refusals:
                raise SetpointError(f"{self.controller} {self._refusals[-1]}")
            if time.monotonic() >= deadline:
                return False
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return True

    def current_state(self, timeout_s: float) -> SaipState:
        """The controller's newest ``~/state``."""
        if not self.spin_until(lambda: bool(self._states), timeout_s):
            raise SetpointError(f"no {self.controller}/state within {timeout_s:g} s: is the "
                                "controller running, and answering joint states?")
        return self._states[-1]

    def publisher(self, msg_type: type, topic: str, timeout_s: float) -> Publisher:
        """A setpoint publisher, once the controller's subscription has matched it."""
        publisher = self.node.create_publisher(msg_type, f"{self.controller}/{topic}",
                                               SETPOINT_QOS)
        if not self.spin_until(lambda: publisher.get_subscription_count() > 0, timeout_s):
            raise SetpointError(f"nobody subscribes to {self.controller}/{topic} after "
                                f"{timeout_s:g} s: is the controller running?")
        return publisher

    def send_pose(self, xyz: Sequence[float], quat_xyzw: Sequence[float] | None,
                  timeout_s: float) -> PoseStamped:
        """Send a pose [m] in the base frame until ``~/state`` shows it as the target."""
        if quat_xyzw is None:
            o = self.current_state(timeout_s).tool_pose.orientation
            quat_xyzw = (o.x, o.y, o.z, o.w)
        msg = PoseStamped()
        msg.header.frame_id = BASE_FRAME
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = xyz
        o.x, o.y, o.z, o.w = unit_quaternion(quat_xyzw)
        publisher = self.publisher(PoseStamped, "target_pose", timeout_s)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._states.clear()
            publisher.publish(msg)
            if self.spin_until(lambda: self._shows(xyz), min(RESEND_S,
                                                            deadline - time.monotonic())):
                return msg
        raise SetpointError(f"{self.controller}/state did not show the target within "
                            f"{timeout_s:g} s: see its log and /diagnostics")

    def send_joints(self, positions: Sequence[float], duration_s: float,
                    timeout_s: float) -> JointTrajectory:
        """Send a one-point joint trajectory [rad], reached ``duration_s`` after it starts."""
        before = self.current_state(timeout_s).target_pose.position
        msg = JointTrajectory()
        msg.joint_names = list(JOINT_NAMES)
        point = JointTrajectoryPoint()
        point.positions = [float(v) for v in positions]
        point.time_from_start = Duration(seconds=duration_s).to_msg()
        msg.points = [point]
        publisher = self.publisher(JointTrajectory, "target_joints", timeout_s)
        settled = time.monotonic() + SETTLE_S
        self.spin_until(lambda: time.monotonic() >= settled, SETTLE_S)
        publisher.publish(msg)
        moved = lambda: bool(self._states) and (  # noqa: E731
            self._states[-1].target_pose.position != before)
        if not self.spin_until(moved, timeout_s):
            raise SetpointError(f"{self.controller}/state shows no moving target within "
                                f"{timeout_s:g} s: see its log and /diagnostics")
        return msg

    def _shows(self, xyz: Sequence[float]) -> bool:
        if not self._states:
            return False
        p = self._states[-1].target_pose.position
        return all(abs(a - b) <= POSITION_TOLERANCE_M for a, b in zip((p.x, p.y, p.z), xyz,
                                                                        strict=True))


def finite_number(text: str) -> float:
    """A command-line number; NaN and infinities are refused, as the controller would."""
    try:
        number = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    try:
        return values.finite_number(number)
    except values.BadValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not finite") from None


def unit_quaternion(quat_xyzw: Sequence[float]) -> tuple[float, float, float, float]:
    """The quaternion scaled to unit norm; a zero one is refused."""
    norm = math.sqrt(sum(v * v for v in quat_xyzw))
    if norm < 1e-9:
        raise SetpointError(f"quaternion {tuple(quat_xyzw)} has no direction")
    x, y, z, w = (v / norm for v in quat_xyzw)
    return x, y, z, w


def _parser(prog: str, description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--controller", default=CONTROLLER,
                        help="the controller node's name (default %(default)s)")
    parser.add_argument("--timeout", type=finite_number, default=10.0,
                        help="longest wait for the controller [s] (default %(default)s)")
    return parser


def _without_ros_args(argv: Sequence[str] | None) -> list[str]:
    """The tool's own arguments (``ros2 run`` may append ``--ros-args ...``)."""
    return remove_ros_args(sys.argv if argv is None else ["", *argv])[1:]


def _run(action: Callable[[Sender], str], args: argparse.Namespace) -> int:
    rclpy.init()
    sender = Sender(args.controller)
    try:
        print(action(sender), flush=True)
        return 0
    except SetpointError as err:
        print(f"not taken: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        sender.node.destroy_node()
        rclpy.try_shutdown()


def send_pose_main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run saip_tools send_pose X Y Z [--quat QX QY QZ QW]``."""
    parser = _parser("send_pose", "Send a pose setpoint in lwr_base_link to the controller.")
    for axis in "xyz":
        parser.add_argument(axis, type=finite_number, help=f"{axis} [m] in lwr_base_link")
    parser.add_argument("--quat", type=finite_number, nargs=4, metavar=("QX", "QY", "QZ", "QW"),
                        help="orientation (scaled to unit norm; default: the tool's now)")
    args = parser.parse_args(_without_ros_args(argv))
    if args.quat is not None:
        try:
            args.quat = unit_quaternion(args.quat)
        except SetpointError as err:
            parser.error(f"--quat: {err}")

    def action(sender: Sender) -> str:
        xyz = (args.x, args.y, args.z)
        msg = sender.send_pose(xyz, args.quat, args.timeout)
        o = msg.pose.orientation
        return (f"target pose taken: xyz {xyz} m, quat xyzw "
                f"({o.x + 0.0:.6g}, {o.y + 0.0:.6g}, {o.z + 0.0:.6g}, {o.w + 0.0:.6g})")  # no -0

    return _run(action, args)


def send_joints_main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run saip_tools send_joints Q1 ... Q7 [--time S]``."""
    parser = _parser("send_joints", "Send joint positions to the controller, reached after "
                     "--time seconds (joint_trajectory_controller's interpolation).")
    parser.add_argument("positions", type=finite_number, nargs=len(JOINT_NAMES),
                        metavar="Q", help=f"positions [rad] of {', '.join(JOINT_NAMES)}")
    parser.add_argument("--time", type=finite_number, default=3.0,
                        help="time from the start to reach them [s] (default %(default)s)")
    args = parser.parse_args(_without_ros_args(argv))
    if args.time <= 0.0:
        parser.error(f"--time {args.time}: must be > 0")

    def action(sender: Sender) -> str:
        sender.send_joints(args.positions, args.time, args.timeout)
        return f"joint target taken: {tuple(args.positions)} rad in {args.time:g} s"

    return _run(action, args)
