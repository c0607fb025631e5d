"""The two reference loops of ``make bench``: the in-process floor and the naive rclpy baseline.

- ``inprocess``: MuJoCo world step + SAIP step in one process, paced at 1 kHz: what the loop
  costs without any middleware (the floor).
- ``ping`` / ``pong``: the naive two-process rclpy loop measured before any project code
  (shared/notes/ros2-jazzy-from-pypi.md): a SingleThreadedExecutor with a 1 kHz
  ``create_timer`` publishing ``sensor_msgs/JointState``; the other side answers each with a
  ``Float64MultiArray`` (Pinocchio terms computed in the callback). ``ping`` writes its
  figures as JSON when stopped (SIGINT/SIGTERM).

Usage: ``python -m harness.bench_loops (inprocess|ping|pong) [--out FILE] [--duration S]``.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import rclpy
from ament_index_python.packages import get_package_share_directory
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from lwr_sim.loop_record import Histogram
from lwr_sim.scene import Scene
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World
from saip_controller.core import RobotModel, SaipController, SaipParameters, SaipTarget

PING, PONG = "bench_ping", "bench_pong"
CYCLE_S = 1e-3


def urdf() -> Path:
    """The project's one LWR 4+ URDF, installed by lwr_sim."""
    return Path(get_package_share_directory("lwr_sim")) / "urdf" / "lwr4plus.urdf"


def summary(latency: Histogram, compute: Histogram, cycles: int, wall_s: float,
            late: int) -> dict[str, object]:
    """The loop.json keys every loop shares."""
    return {
        "state_rate_hz": cycles / wall_s if wall_s else 0.0,
        "command_rate_hz": latency.n / wall_s if wall_s else 0.0,
        "latency_us": {"p50": latency.percentile(50), "p99": latency.percentile(99),
                       "p999": latency.percentile(99.9), "max": latency.max_us},
        "late_fraction": late / cycles if cycles else 1.0,
        "compute_us": {"p50": compute.percentile(50), "p99": compute.percentile(99)},
        "cycles": cycles, "wall_s": wall_s,
    }


def inprocess(duration_s: float) -> dict[str, object]:
    """World + SAIP step paced at 1 kHz in this process; latency = state ready -> torque."""
    world = World(SimParameters(), Scene())
    model = RobotModel(urdf())
    controller = SaipController(model, SaipParameters())
    r = world.reset()
    target = SaipTarget(model.compute(np.asarray(r.q), np.asarray(r.qd)).H_t0)
    latency, compute, period = Histogram(), Histogram(), Histogram()
    cycles = late = 0
    clock = time.perf_counter
    start = clock()
    deadline = start + CYCLE_S
    last = start
    while (now := clock()) - start < duration_s:
        period.add((now - last) * 1e6)
        last = now
        t0 = clock()
        out = controller.step(np.asarray(r.q), np.asarray(r.qd), target, CYCLE_S)
        t1 = clock()
        compute.add((t1 - t0) * 1e6)
        latency.add((t1 - now) * 1e6)
        r = world.step(out.tau_applied)
        cycles += 1
        if clock() > deadline:
            late += 1
        remaining = deadline - clock()
        if remaining > 0:
            time.sleep(remaining)
        deadline += CYCLE_S
    result = summary(latency, compute, cycles, clock() - start, late)
    result["period_us"] = {"p50": period.percentile(50), "p99": period.percentile(99),
                           "max": period.max_us}
    return result


class Ping(Node):
    """1 kHz timer publishing JointState; measures the round trip of each answer."""

    def __init__(self) -> None:
        super().__init__("bench_ping")
        self._pub = self.create_publisher(JointState, PING, 10)
        self.create_subscription(Float64MultiArray, PONG, self._on_pong, 10)
        self.create_timer(CYCLE_S, self._tick)
        self._msg = JointState(name=[f"j{i}" for i in range(7)])
        self.latency = Histogram()
        self.ticks = 0
        self.start = 0.0

    def _tick(self) -> None:
        now = time.monotonic_ns()
        if self.ticks == 0:
            self.start = now * 1e-9
        self.ticks += 1
        self._msg.header.stamp.sec, self._msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        self._msg.position = [0.1] * 7
        self._msg.velocity = [0.0] * 7
        self._pub.publish(self._msg)

    def _on_pong(self, msg: Float64MultiArray) -> None:
        sent_ns = int(msg.data[0]) * 1_000_000_000 + int(msg.data[1])
        self.latency.add((time.monotonic_ns() - sent_ns) * 1e-3)

    def result(self) -> dict[str, object]:
        """Figures since the first tick."""
        wall = time.monotonic() - self.start
        late = self.ticks - int(self.latency.counts[: int(CYCLE_S * 1e6)].sum())
        return summary(self.latency, Histogram(), self.ticks, wall, late)


class Pong(Node):
    """Answers each JointState with Pinocchio terms (the original baseline's work)."""

    def __init__(self) -> None:
        super().__init__("bench_pong")
        self._model = pin.buildModelFromUrdf(str(urdf()))
        self._data = self._model.createData()
        self._frame = self._model.nframes - 1
        self._pub = self.create_publisher(Float64MultiArray, PONG, 10)
        self.create_subscription(JointState, PING, self._on_ping, 10)

    def _on_ping(self, msg: JointState) -> None:
        q, qd = np.asarray(msg.position), np.asarray(msg.velocity)
        pin.computeAllTerms(self._model, self._data, q, qd)
        pin.updateFramePlacements(self._model, self._data)
        jac = pin.getFrameJacobian(self._model, self._data, self._frame,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau = self._data.nle + jac.T @ np.zeros(6)
        stamp = msg.header.stamp
        self._pub.publish(Float64MultiArray(data=[float(stamp.sec), float(stamp.nanosec),
                                                  *tau.tolist()]))


def spin_role(role: str, out: Path | None) -> None:
    """Spin ping or pong until SIGINT/SIGTERM; ping then writes its figures to out."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Ping() if role == "ping" else Pong()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        if isinstance(node, Ping) and out is not None:
            out.write_text(json.dumps(node.result()))
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def main() -> None:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=("inprocess", "ping", "pong"))
    parser.add_argument("--out", type=Path)
    parser.add_argument("--duration", type=float, default=10.0, help="inprocess only [s]")
    args = parser.parse_args()
    if args.role == "inprocess":
        result = json.dumps(inprocess(args.duration))
        if args.out:
            args.out.write_text(result)
        else:
            print(result)
    else:
        spin_role(args.role, args.out)


if __name__ == "__main__":
    main()
