"""The reference loops of ``make bench``: the DDS floor, in-process, and the naive baseline.

- ``floor_ping`` / ``floor_echo``: the best two-process rclpy loop on this machine (raw
  take and publish, hot wait sets, real-time settings as the nodes'): the floor the system's
  latency is judged against (link ``dds``).
- ``floor_krc`` with ``floor_relay`` and ``floor_echo``: the same for the shape of link
  ``fri_udp``: a UDP pinger in the simulated KRC's place sends a measurement-sized datagram
  each cycle; the relay, in lwr_fri's place, publishes it as a JointState (raw) and answers
  with a command-sized datagram once the echo, in the controller's place, has sent it back.
  ``floor_krc`` with ``floor_udp_echo`` (which answers each datagram at once): the shape of
  link ``fri_udp_direct``. None of them does any of the project's per-cycle work.
- ``inprocess``: MuJoCo world step + SAIP step in one process, paced at 1 kHz: what the loop
  costs without any middleware.
- ``ping`` / ``pong``: the naive two-process rclpy loop measured before any project code
  (shared/notes/ros2-jazzy-from-pypi.md): a SingleThreadedExecutor with a 1 kHz
  ``create_timer`` publishing ``sensor_msgs/JointState``; the other side answers each with a
  ``Float64MultiArray`` (Pinocchio terms computed in the callback). ``ping`` writes its
  figures as JSON when stopped (SIGINT/SIGTERM).

Usage: ``python -m tools.bench_loops (inprocess|ping|pong|floor_ping|floor_echo|floor_krc|
floor_relay|floor_udp_echo) [--out FILE] [--duration S] [--cpu N] [--priority P] [--port N]``.
"""

from __future__ import annotations

import argparse
import json
import select
import signal
import socket
import threading
import time
from collections.abc import Callable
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
from saip_common.cdr import JointStateEncoder
from saip_common.fri_protocol import CMD_SIZE, MSR_SIZE
from saip_common.hot_loop import CYCLE_QOS, PUBLISH_QOS, HotSubscription, tune_process
from saip_common.realtime import RealtimeParameters, apply_realtime
from saip_common.stamps import NS_PER_S
from saip_controller.core import RobotModel, SaipController, SaipParameters, SaipTarget

PING, PONG = "bench_ping", "bench_pong"
CYCLE_S = 1e-3
SETTLE_S = 1.0  # after the first answer, before the timed cycles
DISCOVERY_S = 30.0  # longest wait for the other side(s)


def urdf() -> Path:
    """The project's one LWR 4+ URDF, installed by lwr_description."""
    return Path(get_package_share_directory("lwr_description")) / "urdf" / "lwr4plus.urdf"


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
        self._msg.header.stamp.sec, self._msg.header.stamp.nanosec = divmod(now, NS_PER_S)
        self._msg.position = [0.1] * 7
        self._msg.velocity = [0.0] * 7
        self._pub.publish(self._msg)

    def _on_pong(self, msg: Float64MultiArray) -> None:
        sent_ns = int(msg.data[0]) * NS_PER_S + int(msg.data[1])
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


def floor_role(role: str, out: Path | None, duration_s: float, cpu: int, priority: int) -> None:
    """The best loop this machine gives two rclpy processes: a 7-joint JointState and its
    answer, taken and published raw from hot wait sets at both ends, each end with the loop
    nodes' real-time settings (SCHED_FIFO where permitted, on ``cpu``). ``floor_ping`` paces
    it at 1 kHz on absolute deadlines and measures every round trip."""
    rclpy.init()
    node = Node(f"bench_{role}")
    apply_realtime(RealtimeParameters(thread_priority=priority, cpu_affinity=cpu,
                                      lock_memory=False))
    tune_process()
    names = [f"j{i}" for i in range(7)]
    encoder = JointStateEncoder(names)
    ping = role == "floor_ping"
    pub = node.create_publisher(JointState, PING if ping else PONG, PUBLISH_QOS)
    sub = HotSubscription(node, JointState, PONG if ping else PING, CYCLE_QOS, raw=True)
    try:
        if not ping:
            end = time.monotonic() + duration_s + 30.0  # the ping's discovery wait included
            while time.monotonic() < end and rclpy.ok():
                raw = sub.take(0.1)
                if raw is not None:
                    pub.publish(raw)
            return
        wait = time.monotonic() + DISCOVERY_S
        while pub.get_subscription_count() == 0 and time.monotonic() < wait:
            time.sleep(0.05)
        time.sleep(SETTLE_S)  # the answering side's publisher matched too
        zeros = np.zeros(7)

        def round_trip(k: int) -> bool:
            pub.publish(encoder.encode(0, k, zeros, zeros, zeros))
            return sub.take(0.05) is not None

        timed_cycles(round_trip, duration_s, out)
    finally:
        sub.destroy()
        node.destroy_node()
        rclpy.try_shutdown()


def timed_cycles(round_trip: Callable[[int], bool], duration_s: float, out: Path | None
                 ) -> None:
    """Pace ``round_trip(k)`` (True: answered) at 1 kHz on absolute slots for ``duration_s``
    and write the figures every floor shares, with every cycle's round trip, to ``out``."""
    latency, cycles, late = Histogram(), 0, 0
    round_trips: list[float | None] = []  # [µs] of every cycle, None: no answer
    start = time.monotonic()
    slot = start + CYCLE_S
    while (now := time.monotonic()) - start < duration_s:
        if slot > now:
            time.sleep(slot - now)
        t0 = time.monotonic()
        answered = round_trip(cycles)
        t1 = time.monotonic()
        cycles += 1
        round_trips.append((t1 - t0) * 1e6 if answered else None)
        if answered:
            latency.add((t1 - t0) * 1e6)
        late += (not answered) or t1 - slot > CYCLE_S
        slot += CYCLE_S
        if slot < t1:  # overran: the next slot after now, no burst
            slot = t1 + CYCLE_S - (t1 - start) % CYCLE_S
    if out is not None:
        result = summary(latency, Histogram(), cycles, time.monotonic() - start, late)
        out.write_text(json.dumps({**result, "round_trips_us": round_trips}))


def _seq(buf: bytes | bytearray) -> int:
    return int.from_bytes(buf[:4], "little")


def floor_krc(out: Path | None, duration_s: float, cpu: int, priority: int, port: int) -> None:
    """In the simulated KRC's place: a measurement-sized datagram to ``port`` each cycle, its
    sequence number in the first 4 bytes, timed until the answer that carries it (at most
    one cycle: FRI's deadline)."""
    apply_realtime(RealtimeParameters(thread_priority=priority, cpu_affinity=cpu,
                                      lock_memory=False))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.setblocking(False)
        to, buf, payload = ("127.0.0.1", port), bytearray(65536), b"m" * (MSR_SIZE - 4)

        def answer_to(k: int, timeout_s: float) -> bool:
            deadline = time.monotonic() + timeout_s
            while select.select([sock], [], [], max(0.0, deadline - time.monotonic()))[0]:
                sock.recv_into(buf)
                if _seq(buf) == k:
                    return True  # else a stale answer
            return False

        wait, k = time.monotonic() + DISCOVERY_S, 0xFFFFFFFF  # the chain's discovery
        while time.monotonic() < wait:
            sock.sendto(k.to_bytes(4, "little") + payload, to)
            if answer_to(k, 0.05):
                break
        time.sleep(SETTLE_S)

        def round_trip(k: int) -> bool:
            sock.sendto(k.to_bytes(4, "little") + payload, to)
            return answer_to(k, CYCLE_S)

        timed_cycles(round_trip, duration_s, out)


def _answer_datagrams(port: int, duration_s: float, answered: Callable[[int], bool],
                      running: Callable[[], bool] = lambda: True) -> None:
    """On ``port``: each datagram whose sequence number ``answered`` accepts gets a
    command-sized answer carrying it, until the run and the others' start-up are over."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.1)
        buf, payload = bytearray(65536), b"c" * (CMD_SIZE - 4)
        end = time.monotonic() + duration_s + DISCOVERY_S + SETTLE_S
        while time.monotonic() < end and running():
            try:
                _, sender = sock.recvfrom_into(buf)
            except TimeoutError:
                continue
            seq = _seq(buf)
            if answered(seq):
                sock.sendto(seq.to_bytes(4, "little") + payload, sender)


def floor_udp_echo(duration_s: float, cpu: int, priority: int, port: int) -> None:
    """In the controller's place over the direct link: every datagram answered at once."""
    apply_realtime(RealtimeParameters(thread_priority=priority, cpu_affinity=cpu,
                                      lock_memory=False))
    _answer_datagrams(port, duration_s, lambda _: True)


def floor_relay(duration_s: float, cpu: int, priority: int, port: int) -> None:
    """In lwr_fri's place: each datagram published as a JointState (raw), answered once the
    echo (``floor_echo``) sent the same bytes back, at most a cycle later."""
    rclpy.init()
    node = Node("bench_floor_relay")
    apply_realtime(RealtimeParameters(thread_priority=priority, cpu_affinity=cpu,
                                      lock_memory=False))
    tune_process()
    pub = node.create_publisher(JointState, PING, PUBLISH_QOS)
    sub = HotSubscription(node, JointState, PONG, CYCLE_QOS, raw=True)
    encoder, zeros = JointStateEncoder([f"j{i}" for i in range(7)]), np.zeros(7)

    def echoed(seq: int) -> bool:
        mine = encoder.encode(0, seq, zeros, zeros, zeros)
        pub.publish(mine)
        until = time.monotonic() + CYCLE_S
        while (got := sub.take(until - time.monotonic())) is not None:
            if got == mine:
                return True
        return False  # no echo in time: no answer, as lwr_fri

    try:
        _answer_datagrams(port, duration_s, echoed, rclpy.ok)
    finally:
        sub.destroy()
        node.destroy_node()
        rclpy.try_shutdown()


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
    parser.add_argument("role", choices=("inprocess", "ping", "pong", "floor_ping",
                                         "floor_echo", "floor_krc", "floor_relay",
                                         "floor_udp_echo"))
    parser.add_argument("--out", type=Path)
    parser.add_argument("--duration", type=float, default=10.0,
                        help="inprocess and floor only [s]")
    parser.add_argument("--cpu", type=int, default=-1, help="floor only: CPU (-1: any)")
    parser.add_argument("--priority", type=int, default=50,
                        help="floor only: SCHED_FIFO priority (0: normal scheduler)")
    parser.add_argument("--port", type=int, default=0,
                        help="floor_krc: where it sends; floor_relay, floor_udp_echo: where "
                             "they listen")
    args = parser.parse_args()
    if args.role == "floor_krc":
        floor_krc(args.out, args.duration, args.cpu, args.priority, args.port)
    elif args.role == "floor_relay":
        floor_relay(args.duration, args.cpu, args.priority, args.port)
    elif args.role == "floor_udp_echo":
        floor_udp_echo(args.duration, args.cpu, args.priority, args.port)
    elif args.role.startswith("floor"):
        floor_role(args.role, args.out, args.duration, args.cpu, args.priority)
    elif args.role == "inprocess":
        result = json.dumps(inprocess(args.duration))
        if args.out:
            args.out.write_text(result)
        else:
            print(result)
    else:
        spin_role(args.role, args.out)


if __name__ == "__main__":
    main()
