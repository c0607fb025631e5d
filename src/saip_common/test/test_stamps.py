"""Stamps in integer ns agree with rclpy's own conversion, for rclpy's messages and the raw
views of the 1 kHz path alike."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from rclpy.time import Time as RclpyTime
from sensor_msgs.msg import JointState

from saip_common.cdr import JointStateDecoder
from saip_common.stamps import NS_PER_S, header_ns, stamp_ns

SECONDS = st.integers(min_value=0, max_value=2**31 - 1)
NANOSECONDS = st.integers(min_value=0, max_value=NS_PER_S - 1)


@given(SECONDS, NANOSECONDS)
def test_a_stamp_is_the_nanoseconds_rclpy_gives(sec: int, nanosec: int) -> None:
    stamp = Time(sec=sec, nanosec=nanosec)
    assert stamp_ns(stamp) == RclpyTime.from_msg(stamp).nanoseconds
    assert divmod(stamp_ns(stamp), NS_PER_S) == (sec, nanosec)


@given(SECONDS, NANOSECONDS)
def test_a_message_and_its_raw_view_give_the_same_stamp(sec: int, nanosec: int) -> None:
    msg = JointState(name=["a"], position=[0.0], velocity=[0.0])
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    view = JointStateDecoder(("a",)).decode(serialize_message(msg))
    assert stamp_ns(view) == header_ns(msg) == RclpyTime.from_msg(msg.header.stamp).nanoseconds
