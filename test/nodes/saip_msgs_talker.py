"""Publishes one filled-in message of each saip_msgs type, 20 times a second, for the DDS test."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException

from saip_msgs.msg import LinkStatus, SaipState, TorqueCommand

JOINTS = [f"j{i}" for i in range(7)]


def messages() -> dict[str, object]:
    """The messages, with values the test checks field by field."""
    command = TorqueCommand(name=JOINTS, effort=[0.5 * i for i in range(7)])
    command.header.stamp.sec, command.header.stamp.nanosec = 12, 345
    state = SaipState(name=JOINTS, e_max=2.5, p_max=1.5, stiffness_scale=0.25)
    state.tank_energy = [1.0 + i for i in range(7)]
    state.tank_depleted = [i == 2 for i in range(7)]
    state.tool_pose.orientation.w = 1.0
    status = LinkStatus(mode=LinkStatus.MODE_COMMAND, quality=LinkStatus.QUALITY_OK,
                        reason="test", total_misses=7, latency_p99=4e-4)
    return {"/test/command": command, "/test/state": state, "/test/status": status}


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("saip_msgs_talker")
    try:
        pubs = [(node.create_publisher(type(m), topic, 10), m) for topic, m in messages().items()]
        node.create_timer(0.05, lambda: [pub.publish(msg) for pub, msg in pubs])
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
