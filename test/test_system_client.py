"""saip_experiments.system: what the runner and the end-to-end tests read of the running system."""

from __future__ import annotations

import time

from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from saip_experiments.system import COLLECT_QOS, SystemClient
from support.rosproc import isolate_this_process, wait_until

# Three times what a collector's queue holds: unread, it would keep the last third only.
COUNT = 3 * COLLECT_QOS.depth


def test_a_collector_nobody_reads_keeps_every_message_in_order() -> None:
    """A 2 kHz stream, not read until it ended: every message is there, in order, counted and
    stamped as sent (the client's drain thread takes the queue empty)."""
    isolate_this_process()
    with SystemClient("collecting") as reader, SystemClient("streaming") as writer:
        collector = reader.collect(JointState, "/test/stream")
        # the writer keeps all until acknowledged: nothing is lost before the reader matched it
        pub = writer.node.create_publisher(
            JointState, "/test/stream",
            QoSProfile(depth=COUNT, reliability=ReliabilityPolicy.RELIABLE))
        wait_until(lambda: pub.get_subscription_count() > 0, "the collector matched")
        for i in range(COUNT):
            msg = JointState(name=["j"], position=[float(i)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1, i
            pub.publish(msg)
            time.sleep(0.0005)
        assert pub.wait_for_all_acked(Duration(seconds=60))
        wait_until(lambda: len(collector) >= COUNT, f"{COUNT} messages")
        assert len(collector) == COUNT
        assert collector.newest_stamp_ns() == 1_000_000_000 + COUNT - 1
    messages = collector.snapshot()  # what came stays readable once the client closed
    assert [m.header.stamp.nanosec for m in messages] == list(range(COUNT))
    assert [m.position[0] for m in messages] == [float(i) for i in range(COUNT)]
