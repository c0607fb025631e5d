"""Recorder cost at the loop's load: CPU % of one core, CPU µs per message, messages lost.

A script that prints figures, not a timed test. A publisher process sends the three loop
topics (``/joint_states``, ``/torque_command``, ``/saip_controller/state``, the real message
types at the loop's sizes, reliable with a history of 1000 as the nodes publish) at
``--rate`` Hz each, for ``--duration`` s, once the recorder has subscribed to all three. The
recorder's CPU time (utime + stime of every thread, from ``/proc/<pid>/stat``) is read when
publishing starts and when it ends; the recorder is then stopped with SIGINT and its bag
counted against what was published. Each ``--recorder`` file is measured in turn under the
same conditions, e.g. main's recorder beside this tree's::

    git show main:src/saip_tools/saip_tools/record.py > /tmp/recorder_main.py
    python -m tools.bench_recorder --recorder /tmp/recorder_main.py \
        --recorder src/saip_tools/saip_tools/record.py

Usage: ``python -m tools.bench_recorder [--duration 20] [--rate 1000] [--storage mcap]
[--recorder FILE]...`` (default: this tree's src/saip_tools/saip_tools/record.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState

from saip_common.hot_loop import PUBLISH_QOS
from saip_experiments.processes import ProcessGroup
from saip_experiments.runner import LOOP_TOPICS
from saip_msgs.msg import SaipState, TorqueCommand
from tools.bench import cpu_and_rss, ros_env

ROOT = Path(__file__).resolve().parents[1]
JOINTS = [f"lwr_joint_{i}" for i in range(1, 8)]
START_TIMEOUT_S = 60.0


def loop_messages() -> tuple[JointState, TorqueCommand, SaipState]:
    """One message of each loop topic, filled as the nodes fill them (7 joints)."""
    seven = [0.1] * 7
    state = SaipState(name=JOINTS, tank_energy=seven, tank_depleted=[False] * 7,
                      tau_desired=seven, tau_tank=seven, tau_applied=seven, tau_gravity=seven,
                      torque_saturated=[False] * 7)
    return (JointState(name=JOINTS, position=seven, velocity=seven, effort=seven),
            TorqueCommand(name=JOINTS, effort=seven), state)


def publish_main(rate_hz: float, seconds: float) -> None:
    """The load: each loop topic at rate_hz, paced by absolute deadlines, once subscribed."""
    rclpy.init()
    node = rclpy.create_node("bench_recorder_publisher")
    messages = loop_messages()
    publishers = [node.create_publisher(type(m), t, PUBLISH_QOS)
                  for m, t in zip(messages, LOOP_TOPICS, strict=True)]
    while min(p.get_subscription_count() for p in publishers) < 1:
        time.sleep(0.05)
    time.sleep(0.5)  # the recorder's start-up (discovery, first flush) is not the load
    print("publishing", flush=True)
    period_ns, sent = round(1e9 / rate_hz), 0
    start = time.monotonic_ns()
    end = start + round(seconds * 1e9)
    while time.monotonic_ns() < end:
        stamp = node.get_clock().now().to_msg()
        for message, publisher in zip(messages, publishers, strict=True):
            message.header.stamp = stamp
            publisher.publish(message)
        sent += 1
        time.sleep(max(0.0, (start + sent * period_ns - time.monotonic_ns()) / 1e9))
    wall = (time.monotonic_ns() - start) / 1e9
    for publisher in publishers:
        publisher.wait_for_all_acked(Duration(seconds=30))
    print(f"published {sent} per topic in {wall:.3f} s", flush=True)
    node.destroy_node()
    rclpy.shutdown()


@dataclass(frozen=True)
class Result:
    """One recorder's figures over the publishing window."""

    recorder: str
    sent_per_topic: int
    publish_s: float
    """How long the publisher took to send them (the rate it reached)."""
    wall_s: float
    """The CPU window: from the publisher's first message to its last acknowledged one."""
    cpu_s: float
    recorded: dict[str, int]

    def line(self) -> str:
        """The figures as one printed line."""
        messages = self.sent_per_topic * len(LOOP_TOPICS)
        lost = sum(self.sent_per_topic - self.recorded.get(t, 0) for t in LOOP_TOPICS)
        return (f"{self.recorder}: CPU {100 * self.cpu_s / self.wall_s:.1f} % of one core, "
                f"{1e6 * self.cpu_s / messages:.1f} µs per message; "
                f"{messages} messages ({messages / self.publish_s:.0f}/s), lost {lost}; "
                f"bag {self.recorded}")


def measure(recorder: Path, storage: str, rate_hz: float, seconds: float, out: Path) -> Result:
    """Run one recorder against the publisher; its CPU while publishing and its bag."""
    bag = out / "bag"
    shutil.rmtree(bag, ignore_errors=True)
    env = {**os.environ, **ros_env(101 + os.getpid() % 100)}
    with ProcessGroup(out, env) as procs:
        rec = procs.start("recorder", [sys.executable, str(recorder), "-o", str(bag),
                                       "-s", storage, *LOOP_TOPICS])
        pub = procs.start("publisher", [sys.executable, "-m", "tools.bench_recorder",
                                        "--publish", "--rate", str(rate_hz),
                                        "--duration", str(seconds)])
        pub.wait_for_output("publishing", START_TIMEOUT_S)
        (cpu0, _), t0 = cpu_and_rss(rec.pid), time.monotonic()
        pub.wait_for_output("published ", seconds + START_TIMEOUT_S)  # all acknowledged
        (cpu1, _), t1 = cpu_and_rss(rec.pid), time.monotonic()
        words = pub.output().split("published ")[1].split()  # N per topic in T s
        rec.send(signal.SIGINT)
        if rec.wait(timeout_s=30.0) != 0:
            raise RuntimeError(f"recorder failed:\n{rec.output()}")
    with Reader(bag) as reader:
        recorded = {c.topic: c.msgcount for c in reader.connections}
    return Result(recorder=str(recorder), sent_per_topic=int(words[0]),
                  publish_s=float(words[4]), wall_s=t1 - t0,
                  cpu_s=cpu1 - cpu0, recorded=recorded)


def main() -> None:
    """Measure each recorder in turn; print one line each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="publishing time [s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="per topic [Hz]")
    parser.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap")
    parser.add_argument("--recorder", type=Path, action="append",
                        help="recorder script to measure (repeatable)")
    parser.add_argument("--publish", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish_main(args.rate, args.duration)
        return
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for recorder in args.recorder or [ROOT / "src" / "saip_tools" / "saip_tools" / "record.py"]:
            print(measure(recorder, args.storage, args.rate, args.duration, Path(tmp)).line(),
                  flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
