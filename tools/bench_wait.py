"""The CPU a wait until the slot costs a 1 kHz loop: a hot wait set against a sleep.

A script that prints figures, not a timed test. Why it exists: lwr_sim waits from the closed
cycle until its next slot, and used to do it on its command subscription
(`saip_common.hot_loop.HotSubscription.take`), which builds and tears down a wait set per
call; it now sleeps (`lwr_sim.sim_node.LwrSimNode._take_repeats`, docs/performance.md). Each
iteration waits 0.5 ms (on a subscription nobody publishes to, or in ``time.sleep``), then
sleeps 0.4 ms more, as the rest of a cycle; it prints the thread's CPU per iteration and the
wait's overshoot past its deadline, for ``--rounds`` alternating rounds of each, on CPU 0.
It needs ROS (``source env.sh``) and runs on its own ROS domain, localhost only. Usage:

    python -m tools.bench_wait [--iterations 3000] [--rounds 2]
"""

from __future__ import annotations

import argparse
import os
import time

# One domain of its own (as tools.bench), set before rclpy reads it.
os.environ.update({"ROS_DOMAIN_ID": str(101 + os.getpid() % 100),
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from saip_common.hot_loop import CYCLE_QOS, HotSubscription

WAIT_S = 0.0005
REST_S = 0.0004


def _round(wait: object, iterations: int) -> tuple[float, float, float]:
    """CPU per iteration [µs] and the overshoot's p50 and p99 [µs]."""
    over = []
    cpu0 = time.thread_time_ns()
    for _ in range(iterations):
        deadline = time.monotonic() + WAIT_S
        wait(deadline)  # type: ignore[operator]
        over.append(time.monotonic() - deadline)
        time.sleep(REST_S)
    cpu = (time.thread_time_ns() - cpu0) / iterations / 1e3
    over.sort()
    return cpu, over[iterations // 2] * 1e6, over[int(iterations * 0.99)] * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    os.sched_setaffinity(0, {0})
    rclpy.init()
    node = Node("bench_wait")
    hot = HotSubscription(node, JointState, "bench_wait_nobody", CYCLE_QOS, raw=True)
    waits = {"wait set": lambda deadline: hot.take(deadline - time.monotonic()),
             "sleep": lambda deadline: time.sleep(max(0.0, deadline - time.monotonic()))}
    try:
        for _ in range(args.rounds):
            for name, wait in waits.items():
                cpu, p50, p99 = _round(wait, args.iterations)
                print(f"{name:8s}: {cpu:6.1f} µs of CPU per iteration (the wait and a "
                      f"{REST_S * 1e3:.1f} ms sleep); overshoot p50 {p50:.0f}, p99 {p99:.0f} µs")
    finally:
        hot.destroy()
        node.destroy_node()
        rclpy.shutdown()
    print(f"  load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
