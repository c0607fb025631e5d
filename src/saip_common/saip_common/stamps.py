"""Stamps as integer nanoseconds: the arithmetic of ``builtin_interfaces/Time``, once.

Why integers: a cycle's stamp must compare and subtract exactly (float seconds lose the
nanoseconds after a few days of stamps). Why not ``rclpy.time.Time``: it accepts only rclpy's
message class, so a bag reader's messages (rosbags) and the raw-CDR views of the 1 kHz path
(`saip_common.cdr`) would need a second copy anyway, and it costs an object per message. ROS-free.
"""

from __future__ import annotations

from typing import Protocol

NS_PER_S = 1_000_000_000


class Stamp(Protocol):
    """Anything shaped like builtin_interfaces/Time: rclpy's, rosbags', a CDR view."""

    sec: int
    nanosec: int


def stamp_ns(stamp: Stamp) -> int:
    """A stamp (sec, nanosec) as integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def header_ns(msg: object) -> int:
    """The header stamp of a message with a std_msgs/Header, as integer nanoseconds."""
    return stamp_ns(msg.header.stamp)  # type: ignore[attr-defined]
