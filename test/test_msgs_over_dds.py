"""saip_msgs: every message type built by colcon crosses DDS between two processes intact."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor

from saip_msgs.msg import LinkStatus, SaipState, TorqueCommand
from support.rosproc import GraphProbe, ProcessGroup, wait_until

TALKER = Path(__file__).parent / "nodes" / "saip_msgs_talker.py"


def test_each_message_type_crosses_dds(tmp_path: Path) -> None:
    received: dict[str, object] = {}
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        procs.start("talker", [sys.executable, str(TALKER)])
        node = graph.node
        assert node is not None
        for topic, msg_type in (
            ("/test/command", TorqueCommand),
            ("/test/state", SaipState),
            ("/test/status", LinkStatus),
        ):
            node.create_subscription(
                msg_type, topic, lambda m, t=topic: received.setdefault(t, m), 10
            )
        executor = SingleThreadedExecutor(context=graph.context)
        executor.add_node(node)

        def all_received() -> bool:
            executor.spin_once(timeout_sec=0.1)
            return len(received) == 3

        wait_until(all_received, "one message on each test topic")
        executor.shutdown()

    command = received["/test/command"]
    assert isinstance(command, TorqueCommand)
    assert list(command.name) == [f"j{i}" for i in range(7)]
    assert list(command.effort) == pytest.approx([0.5 * i for i in range(7)])
    assert (command.header.stamp.sec, command.header.stamp.nanosec) == (12, 345)

    state = received["/test/state"]
    assert isinstance(state, SaipState)
    assert (state.e_max, state.p_max, state.stiffness_scale) == (2.5, 1.5, 0.25)
    assert list(state.tank_energy) == [1.0 + i for i in range(7)]
    assert list(state.tank_depleted) == [i == 2 for i in range(7)]
    assert state.tool_pose.orientation.w == 1.0

    status = received["/test/status"]
    assert isinstance(status, LinkStatus)
    assert (status.mode, status.quality) == (LinkStatus.MODE_COMMAND, LinkStatus.QUALITY_OK)
    assert (status.reason, status.total_misses, status.latency_p99) == ("test", 7, 4e-4)
