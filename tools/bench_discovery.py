"""How long a fresh process takes to discover a running one on this host (prints figures).

A script that prints figures, not a timed test. Why it exists: every test, tool and `ros2`
stand-in command starts a process beside running ones and waits for discovery, which on this
machine is bimodal: about 0.15 s, or up to Fast DDS' next periodic announcement (3 s) when a
fresh participant drops the running one's immediate answer (docs/performance.md, "Discovery
on localhost"). One process publishes a String at 100 Hz; then ``--starts`` fresh processes,
each after a random 0-3 s pause, time their node's creation to the publisher's first sight
and to its first message. The environment is the caller's (``FASTRTPS_DEFAULT_PROFILES_FILE``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``), so that variants are compared by setting them; its own
``ROS_DOMAIN_ID`` (``--domain``). Usage (``source env.sh`` first):

    python -m tools.bench_discovery [--starts 20] [--domain 121]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import statistics
import subprocess
import sys
import time

TOPIC = "/discovery_probe"
TIMEOUT_S = 8.0
SLOW_S = 1.0  # beyond this a start waited for a periodic announcement


def publish() -> None:
    """The running process: a String on `TOPIC` at 100 Hz until terminated."""
    import rclpy  # noqa: PLC0415 - the driver itself needs no ROS
    from rclpy.executors import ExternalShutdownException  # noqa: PLC0415
    from rclpy.node import Node  # noqa: PLC0415
    from std_msgs.msg import String  # noqa: PLC0415

    rclpy.init()
    node = Node("discovery_probe_pub")
    pub = node.create_publisher(String, TOPIC, 10)
    node.create_timer(0.01, lambda: pub.publish(String(data="probe")))
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):  # terminated
        rclpy.spin(node)


def subscribe() -> None:
    """A fresh process: prints one JSON line, seconds from just before its node's creation
    to the publisher's sight (``publisher_s``) and to the first message (``message_s``), each
    null if not within `TIMEOUT_S`."""
    import rclpy  # noqa: PLC0415
    from rclpy.node import Node  # noqa: PLC0415
    from std_msgs.msg import String  # noqa: PLC0415

    rclpy.init()
    start = time.monotonic()
    node = Node(f"discovery_probe_sub_{os.getpid()}")
    got: list[float] = []
    node.create_subscription(String, TOPIC, lambda _: got or got.append(time.monotonic()), 10)
    seen = None
    while time.monotonic() - start < TIMEOUT_S and not (seen and got):
        if seen is None and node.count_publishers(TOPIC) > 0:
            seen = time.monotonic()
        rclpy.spin_once(node, timeout_sec=0.005)
    print(json.dumps({"publisher_s": seen and seen - start,
                      "message_s": got[0] - start if got else None}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def figures(values: list[float | None]) -> dict[str, object]:
    found = sorted(v for v in values if v is not None)
    return {"starts": len(values), "slow": sum(v is None or v > SLOW_S for v in values),
            "min_s": found[0] if found else None,
            "median_s": statistics.median(found) if found else None,
            "max_s": found[-1] if found else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=20)
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID (default: one of 101-200, from the pid)")
    parser.add_argument("--role", choices=("drive", "publish", "subscribe"), default="drive",
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == "publish":
        publish()
        return
    if args.role == "subscribe":
        subscribe()
        return
    env = {**os.environ, "ROS_DOMAIN_ID": str(101 + os.getpid() % 100 if args.domain is None
                                               else args.domain)}
    me = [sys.executable, "-m", "tools.bench_discovery", "--role"]
    publisher = subprocess.Popen([*me, "publish"], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    rows = []
    try:
        time.sleep(4.0)  # running, and past its initial announcements
        for _ in range(args.starts):
            time.sleep(random.uniform(0.0, 3.0))  # any phase of its announcement period
            out = subprocess.run([*me, "subscribe"], env=env, capture_output=True, text=True,
                                 timeout=TIMEOUT_S + 20.0, check=True).stdout
            rows.append(json.loads(out.splitlines()[-1]))
    finally:
        publisher.terminate()
        publisher.wait(10.0)
    print(json.dumps({
        "environment": {k: env.get(k) for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE",
                                                "FASTRTPS_DEFAULT_PROFILES_FILE")},
        "publisher_seen": figures([r["publisher_s"] for r in rows]),
        "first_message": figures([r["message_s"] for r in rows])}, indent=2))


if __name__ == "__main__":
    main()
