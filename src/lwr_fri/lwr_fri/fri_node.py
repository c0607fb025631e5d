"""The ``lwr_fri`` node: the remote side of FRI 1.0 for the KUKA LWR 4+, between a KRC (real,
or lwr_sim with ``link:=fri_udp``) and ROS.

One cycle, in the main thread (the hot path of `saip_common.hot_loop`, as lwr_sim's and the
controller's):

1. wait for a measurement datagram on ``listen_host:listen_port``; take whatever else is
   queued too and judge every one (`RemoteSide`): only the newest valid one is used, the
   others count as superseded. Refused datagrams are counted by reason and logged (throttled);
2. publish it on ``joint_states`` (raw CDR) with its stamp, and every ``status_decimation``
   measurements ``/lwr_sim/link_status`` from its interface fields;
3. take ``torque_command`` until the one carrying this stamp arrives, at most
   ``answer_timeout`` (0: the KRC's cycle); answer with one ``tFriCmdData`` (joint impedance,
   zero stiffness, ``addJntTrq`` = the efforts) to the address the measurement came from.
   No valid answer in time: nothing is sent, and the KRC bridges or stops, as it would for a
   lost packet. A command that is not finite or names other joints is never forwarded.

The datagram counters go to ``/diagnostics`` every ``diagnostics_period``.
"""

from __future__ import annotations

import select
import socket
import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState

from lwr_description import BASE_FRAME, JOINT_NAMES
from lwr_fri.parameters import SCHEMA, FriParameters
from lwr_fri.remote import Measurement, Refusal, RemoteSide
from saip_common import fri_protocol as fri
from saip_common.cdr import CdrError, JointStateEncoder, TorqueCommandDecoder
from saip_common.fri_protocol import FriState
from saip_common.hot_loop import CYCLE_QOS, PUBLISH_QOS, GcPacer, HotSubscription, run_cycle_node
from saip_common.percentiles import nearest_rank
from saip_common.ros import ParameterBinding
from saip_common.schema import ParameterError
from saip_common.stamps import NS_PER_S, stamp_ns
from saip_msgs.msg import LinkStatus, TorqueCommand

NODE_NAME = "lwr_fri"
RECV_BYTES = 65536  # any UDP datagram whole, so that a wrong size is reported as it came
WAIT_STEP_S = 0.1  # longest blocking wait before looking at the stop flag
LOG_PERIOD_S = 1.0  # refused datagrams: one warning per reason and period
DRAIN_MAX = 64  # datagrams judged per cycle at most (the rest wait in the socket buffer)
TURNAROUND_WINDOW = 100  # measurements whose turnaround the link status summarizes


class LwrFriNode(Node):
    """Publishes the KRC's measurements as joint states and answers them with torques."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self._params = ParameterBinding(self, SCHEMA)
        p: FriParameters = self._params.current
        self._remote = RemoteSide(p.krc_host, p.krc_port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((p.listen_host, p.listen_port))
        except OSError as exc:
            self._sock.close()
            raise ParameterError("listen_port", p.listen_port, f"cannot bind "
                                 f"{p.listen_host}:{p.listen_port}: {exc}") from exc
        self._sock.setblocking(False)  # waits go through poll: no timeout syscalls per datagram
        self._poll = select.poll()
        self._poll.register(self._sock, select.POLLIN)
        self._buf = bytearray(RECV_BYTES)
        self._view = memoryview(self._buf)
        # After the bind: the harness takes this publisher in the graph as "listening".
        self._pub_state = self.create_publisher(JointState, "joint_states", PUBLISH_QOS)
        self._pub_status = self.create_publisher(LinkStatus, "/lwr_sim/link_status",
                                                 PUBLISH_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._commands = HotSubscription(self, TorqueCommand, "torque_command", CYCLE_QOS,
                                         raw=True)
        self._encoder = JointStateEncoder(JOINT_NAMES, BASE_FRAME)
        self._decoder = TorqueCommandDecoder(JOINT_NAMES)
        self._cmd = fri.CmdWriter()
        self._send_seq = 0
        self._turnaround: deque[float] = deque(maxlen=TURNAROUND_WINDOW)  # [s]
        self._answers = dict.fromkeys(("answered", "unanswered", "consecutive_unanswered",
                                       "late", "duplicates", "unknown_stamps", "rejected",
                                       "superseded", "faults"), 0)
        self._answered_stamp = -1
        self._warned: dict[str, float] = {}  # refusal reason -> when last logged (monotonic)
        self._last_state = FriState.OFF
        self._stop = False
        self.get_logger().info(
            f"FRI 1.0 remote side on {p.listen_host}:{p.listen_port} (UDP), KRC "
            f"{self._remote.krc_address}:{p.krc_port or 'any port'}")

    def stop(self) -> None:
        """Make the cycle loop return (from another thread)."""
        self._stop = True

    def destroy_node(self) -> None:
        """Close the socket, release the hot subscription's wait set, then the node."""
        self._sock.close()
        self._commands.destroy()
        super().destroy_node()

    # --- the cycle -------------------------------------------------------------------------

    def run(self) -> None:
        """The cycle loop, until `stop` or shutdown; call from the main thread."""
        gc_pacer = GcPacer()
        next_diagnostics = time.monotonic()
        accepted = 0
        try:
            while not self._stop and self.context.ok():
                got = self._receive()
                if got is not None:
                    m, received, sender = got
                    if m.qd is not None:
                        accepted += 1
                        self._cycle(m, received, sender, accepted)
                    self._note_mode(m)
                if time.monotonic() >= next_diagnostics:
                    self._publish_diagnostics()
                    next_diagnostics = time.monotonic() + self._params.current.diagnostics_period
                gc_pacer.cycle_done()
        finally:
            gc_pacer.stop()

    def _receive(self) -> tuple[Measurement, float, tuple[str, int]] | None:
        """The newest valid measurement queued (waiting up to `WAIT_STEP_S` for the first
        datagram), its receive time and sender; every datagram read is judged and counted.
        At most `DRAIN_MAX` are read per call, so a flood cannot hold the cycle here."""
        newest: tuple[Measurement, float, tuple[str, int]] | None = None
        wait_ms = WAIT_STEP_S * 1e3
        for _ in range(DRAIN_MAX):
            if not self._poll.poll(wait_ms):
                break
            wait_ms = 0  # then only what is already queued
            try:
                n, sender = self._sock.recvfrom_into(self._buf)
            except BlockingIOError:  # nothing after all
                break
            except OSError as exc:  # a socket error the kernel queued: nothing to read
                self.get_logger().warning(f"receive failed: {exc}", throttle_duration_sec=1.0)
                break
            received = time.monotonic()
            verdict = self._remote.receive(bytes(self._view[:n]), sender)
            if isinstance(verdict, Refusal):
                self._warn_refusal(verdict, sender, received)
                continue
            if verdict.new_session:
                self.get_logger().info(f"KRC session from {sender[0]}:{sender[1]}: "
                                       f"sendSeqCount {verdict.seq}, stamp {verdict.stamp_ns} ns")
            if newest is not None and newest[0].qd is not None:
                self._answers["superseded"] += 1
            newest = (verdict, received, sender)
        return newest

    def _warn_refusal(self, refusal: Refusal, sender: tuple[str, int], now: float) -> None:
        """Log a refused datagram, at most once a second per reason (a flood of one kind
        never hides another)."""
        if now - self._warned.get(refusal.reason, -LOG_PERIOD_S) < LOG_PERIOD_S:
            return
        self._warned[refusal.reason] = now
        self.get_logger().warning(
            f"datagram from {sender[0]}:{sender[1]} refused ({refusal.reason}): "
            f"{refusal.detail}; {self._remote.counts[refusal.reason]} so far")

    def _cycle(self, m: Measurement, received: float, sender: tuple[str, int],
               accepted: int) -> None:
        sec, nanosec = divmod(m.stamp_ns, NS_PER_S)
        self._pub_state.publish(self._encoder.encode(sec, nanosec, m.q, m.qd, m.tau_msr))
        p = self._params.current
        deadline = received + (p.answer_timeout or m.cmd_sample_time)
        tau = self._answer_for(m.stamp_ns, deadline)
        a = self._answers
        if tau is None:
            a["unanswered"] += 1
            a["consecutive_unanswered"] += 1
        else:
            self._cmd_out(m, tau, sender)
            self._turnaround.append(time.monotonic() - received)
            a["answered"] += 1
            a["consecutive_unanswered"] = 0
        if accepted % p.status_decimation == 0:
            self._pub_status.publish(self._status_msg(m, sec, nanosec))

    def _answer_for(self, wanted_ns: int, deadline: float) -> np.ndarray | None:
        """The efforts of the torque_command stamped ``wanted_ns``, taken until ``deadline``
        (monotonic); None if none valid came."""
        a = self._answers
        while True:
            raw = self._commands.take(min(deadline - time.monotonic(), WAIT_STEP_S))
            if raw is None:
                if time.monotonic() >= deadline or self._stop or not self.context.ok():
                    return None
                continue
            try:
                msg = self._decoder.decode(raw)
            except CdrError as exc:
                self._reject(f"not a TorqueCommand: {exc}")
                continue
            stamp = stamp_ns(msg)
            if stamp == self._answered_stamp:
                a["duplicates"] += 1
            elif stamp < wanted_ns:
                a["late"] += 1  # it answers a measurement already given up on
            elif stamp > wanted_ns:
                a["unknown_stamps"] += 1
            elif msg.name != JOINT_NAMES or len(msg.effort) != len(JOINT_NAMES):
                self._reject(f"names {list(msg.name)}, {len(msg.effort)} efforts")
            elif not np.all(np.isfinite(msg.effort)):
                self._reject("not finite")
            else:
                self._answered_stamp = stamp
                return msg.effort

    def _reject(self, reason: str) -> None:
        self._answers["rejected"] += 1
        self.get_logger().warning(f"torque command rejected ({reason}); not sent to the KRC",
                                  throttle_duration_sec=1.0)

    def _cmd_out(self, m: Measurement, tau: np.ndarray, sender: tuple[str, int]) -> None:
        self._send_seq = (self._send_seq + 1) & 0xFFFF
        raw = self._cmd.encode(self._send_seq, m.seq, m.q, tau)
        try:
            self._sock.sendto(raw, sender)
        except OSError as exc:  # e.g. the KRC's port closed (ICMP unreachable): a lost answer
            self.get_logger().warning(f"answer to {sender[0]}:{sender[1]} not sent: {exc}",
                                      throttle_duration_sec=1.0)

    def _note_mode(self, m: Measurement) -> None:
        if m.state is not self._last_state:
            if m.state is FriState.COMMAND:
                self.get_logger().info("KRC -> COMMAND")
            elif self._last_state is FriState.OFF:  # the link opening: as expected
                self.get_logger().info(f"KRC in {m.state.name} (quality {m.quality.name})")
            else:
                self.get_logger().error(f"KRC -> {m.state.name} (quality {m.quality.name})")
                if self._last_state is FriState.COMMAND:
                    self._answers["faults"] += 1
            self._last_state = m.state

    # --- observers -------------------------------------------------------------------------

    def _status_msg(self, m: Measurement, sec: int, nanosec: int) -> LinkStatus:
        a = self._answers
        turnaround = np.asarray(self._turnaround) if self._turnaround else np.zeros(1)
        p50, p99 = nearest_rank(turnaround, (50.0, 99.0))
        msg = LinkStatus(
            mode=(LinkStatus.MODE_COMMAND if m.state is FriState.COMMAND
                  else LinkStatus.MODE_MONITOR),
            quality=int(m.quality), braking=m.braking,
            reason="none" if m.state is FriState.COMMAND else "krc_monitor",
            cycles=self._remote.counts["accepted"], answered=a["answered"],
            consecutive_misses=a["consecutive_unanswered"], total_misses=m.miss_counter,
            late=a["late"], duplicates=a["duplicates"], unknown_stamps=a["unknown_stamps"],
            rejected=a["rejected"], faults=a["faults"], answer_rate=m.answer_rate,
            miss_rate=m.miss_rate, latency_mean=m.latency, latency_p50=p50,
            latency_p99=p99, latency_max=float(turnaround.max()), jitter=m.jitter)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = BASE_FRAME
        return msg

    def _publish_diagnostics(self) -> None:
        counts = {**self._remote.counts, **self._answers}
        refused = sum(v for k, v in self._remote.counts.items()
                      if k not in ("accepted", "sessions", "lost"))
        status = DiagnosticStatus(
            name=f"{NODE_NAME}: FRI datagrams",
            level=DiagnosticStatus.WARN if refused else DiagnosticStatus.OK,
            message=f"{refused} refused" if refused else "ok", hardware_id="KRC")
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(counts.items())]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(msg)


def _finish(node: LwrFriNode) -> None:
    node.stop()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run lwr_fri lwr_fri``."""
    run_cycle_node(LwrFriNode, NODE_NAME, args, before_destroy=_finish)
