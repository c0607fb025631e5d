"""A misbehaving setpoint source: COUNT pose setpoints at RATE Hz, paced against the clock.

Usage: ``python test/nodes/setpoint_flood.py COUNT RATE X Y Z QX QY QZ QW``. The position
wobbles by up to 1 cm in y so that consecutive setpoints differ; the last one is exactly
(X, Y, Z). Before the flood, a probe setpoint (1.5 cm off in y) is sent until the controller's
``~/state`` shows it as its target: the controller has then read a sample of this writer, and
counts every gap after it as superseded. Prints ``sent N at R Hz after P probes`` when done.
"""

from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from saip_msgs.msg import SaipState

PROBE_EVERY_S = 0.5
PROBE_TIMEOUT_S = 60.0


def main() -> None:
    count, rate = int(sys.argv[1]), float(sys.argv[2])
    x, y, z, *quaternion = (float(v) for v in sys.argv[3:10])
    rclpy.init()
    node = Node("setpoint_flood")
    publisher = node.create_publisher(PoseStamped, "/saip_controller/target_pose", 10)
    msg = PoseStamped()
    msg.header.frame_id = "lwr_base_link"
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = quaternion
    p = msg.pose.position
    # Discovery is asymmetric: the writer may see the controller's reader before that reader
    # has matched the writer, and samples sent in between are dropped before the reader's
    # sequence-number accounting can see them (a clean-clone CI run lost over 1 % that way).
    probe_y = y + 0.015
    targets: list[float] = []
    states = node.create_subscription(SaipState, "/saip_controller/state",
                                      lambda s: targets.append(s.target_pose.position.y),
                                      qos_profile_sensor_data)
    p.x, p.y, p.z = x, probe_y, z
    probes, deadline = 0, time.monotonic() + PROBE_TIMEOUT_S
    while not (targets and abs(targets[-1] - probe_y) < 1e-9):
        if time.monotonic() > deadline:
            print("the controller never took the probe setpoint", flush=True)
            sys.exit(1)
        publisher.publish(msg)
        probes += 1
        until = time.monotonic() + PROBE_EVERY_S
        while time.monotonic() < until and not (targets and abs(targets[-1] - probe_y) < 1e-9):
            rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(states)
    start = time.perf_counter()
    for i in range(count):
        while time.perf_counter() - start < i / rate:
            pass
        p.x, p.y, p.z = x, y + (0.0 if i == count - 1 else 0.01 * ((i % 100) / 100.0)), z
        publisher.publish(msg)
    print(f"sent {count} at {count / (time.perf_counter() - start):.0f} Hz after {probes} "
          "probes", flush=True)
    time.sleep(1.0)  # let reliable delivery finish before the publisher goes away
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
