"""The remote side's UDP endpoint of FRI 1.0, without ROS: measurements in, answers out.

Why apart from the node: two executables are the remote side of a KRC. ``lwr_fri`` bridges
the datagrams to ROS topics for a controller in another process; ``saip_controller`` with
``link:=fri_udp`` answers them itself, in its own cycle (no DDS round trip in the loop, as
ros2_control runs a hardware interface in the controllers' process). Both receive, judge,
answer and summarize the link here, once.

Receiving drains the socket: every datagram queued is judged (`RemoteSide`), only the newest
valid one is answered; the older valid ones count as ``superseded`` and come with it, for a
caller that publishes every measurement. Answering sends one
``tFriCmdData`` (joint impedance, zero stiffness, ``addJntTrq``) to the address the
measurement came from.
"""

from __future__ import annotations

import select
import socket
import time
from collections import deque
from typing import Any, NamedTuple, Protocol

import numpy as np

from lwr_fri.remote import Measurement, Refusal, RemoteSide
from saip_common import fri_protocol as fri
from saip_common.fri_protocol import FriState
from saip_common.percentiles import nearest_rank
from saip_common.schema import ParameterError

RECV_BYTES = 65536  # any UDP datagram whole, so that a wrong size is reported as it came
# Datagrams judged per call at most (the rest wait in the socket buffer): more than the buffer
# holds, so that after a stall the whole backlog is judged and the newest answered at once
# (with 64, the answers went to measurements up to 64 ms old until the backlog was worked
# off, and the link's quality stayed UNACCEPTABLE for seconds); a flood from the KRC's address
# holds a call for at most this many judgements (~20 µs each).
DRAIN_MAX = 4096
# The socket's receive buffer, asked for (Linux caps the request at net.core.rmem_max and
# doubles it): the measurements a stalled remote side finds queued instead of lost. The
# default 208 KiB holds 92 tFriMsrData (92 ms at 1 kHz); 4 MiB asked for hold over 3 s.
RECEIVE_BUFFER_BYTES = 4 << 20
QUEUED_BYTES = 2315  # buffer bytes one queued tFriMsrData takes (212 992 hold 92; Linux x86-64)
TURNAROUND_WINDOW = 100  # measurements whose turnaround the link summary covers
LOG_PERIOD_S = 1.0  # refused datagrams: one warning per reason and period


class Received(NamedTuple):
    """The measurement to answer: when it was read (monotonic [s]) and who sent it; the older
    measurements (with a velocity) it superseded, oldest first."""

    measurement: Measurement
    received: float
    sender: tuple[str, int]
    superseded: tuple[Measurement, ...] = ()


class Turnaround(NamedTuple):
    """Measurement received -> answer sent over the last `TURNAROUND_WINDOW` answers [s]."""

    p50: float
    p99: float
    max: float


class Logger(Protocol):
    """What the endpoint logs through (an rclpy node's logger)."""

    def info(self, message: str, **kwargs: Any) -> Any: ...

    def warning(self, message: str, **kwargs: Any) -> Any: ...

    def error(self, message: str, **kwargs: Any) -> Any: ...


class FriEndpoint:
    """A bound UDP socket that judges the KRC's datagrams and sends the answers.

    Logs where it listens once, one warning per refused datagram reason and second (a flood of
    one kind never hides another), one line per new KRC session and per change of the KRC's
    mode (an error when it leaves COMMAND, counted in ``faults``).
    """

    def __init__(self, listen_host: str, listen_port: int, krc_host: str, krc_port: int,
                 logger: Logger) -> None:
        self.remote = RemoteSide(krc_host, krc_port)
        self._log = logger
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((listen_host, listen_port))
        except OSError as exc:
            self._sock.close()
            raise ParameterError("listen_port", listen_port, f"cannot bind "
                                 f"{listen_host}:{listen_port}: {exc}") from exc
        self.local_address: tuple[str, int] = self._sock.getsockname()  # port 0: the kernel's
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        self.receive_buffer_bytes = self._sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        self._sock.setblocking(False)  # waits go through poll: no timeout syscalls per datagram
        self._poll = select.poll()
        self._poll.register(self._sock, select.POLLIN)
        self._buf = bytearray(RECV_BYTES)
        self._view = memoryview(self._buf)
        self._cmd = fri.CmdWriter()
        self._send_seq = 0
        self._turnaround: deque[float] = deque(maxlen=TURNAROUND_WINDOW)
        self._warned: dict[str, float] = {}  # refusal reason -> when last logged (monotonic)
        self._last_state = FriState.OFF
        self.superseded = 0  # valid measurements a newer one replaced before an answer
        self.answered = 0
        self.faults = 0  # the KRC left COMMAND
        logger.info(f"FRI 1.0 remote side on {listen_host}:{self.local_address[1]} (UDP), "
                    f"KRC {self.remote.krc_address}:{krc_port or 'any port'}")
        if self.receive_buffer_bytes < 2 * RECEIVE_BUFFER_BYTES:  # capped by rmem_max
            logger.warning(
                f"receive buffer {self.receive_buffer_bytes} bytes (net.core.rmem_max): a "
                f"stall of this process longer than about "
                f"{self.receive_buffer_bytes // QUEUED_BYTES} cycles loses measurements; "
                f"sysctl net.core.rmem_max={RECEIVE_BUFFER_BYTES} keeps over 3 s of them")

    def close(self) -> None:
        """Release the socket."""
        self._sock.close()

    def receive(self, wait_s: float) -> Received | None:
        """The newest valid measurement queued, waiting up to ``wait_s`` [s] for the first
        datagram; every datagram read is judged and counted. A session's first measurement
        (no velocity yet, ``qd`` None) is returned too: it sets the KRC's state."""
        newest: Received | None = None
        older: list[Measurement] = []
        wait_ms = wait_s * 1e3
        for _ in range(DRAIN_MAX):
            if not self._poll.poll(wait_ms):
                break
            wait_ms = 0  # then only what is already queued
            try:
                n, sender = self._sock.recvfrom_into(self._buf)
            except BlockingIOError:  # nothing after all
                break
            except OSError as exc:  # a socket error the kernel queued: nothing to read
                self._log.warning(f"receive failed: {exc}", throttle_duration_sec=1.0)
                break
            received = time.monotonic()
            verdict = self.remote.receive(bytes(self._view[:n]), sender)
            if isinstance(verdict, Refusal):
                self._warn_refusal(verdict, sender, received)
                continue
            if verdict.new_session:
                self._log.info(f"KRC session from {sender[0]}:{sender[1]}: sendSeqCount "
                               f"{verdict.seq}, stamp {verdict.stamp_ns} ns")
            if newest is not None and newest.measurement.qd is not None:
                self.superseded += 1
                older.append(newest.measurement)
            newest = Received(verdict, received, sender)
        if newest is None:
            return None
        self._note_state(newest.measurement)
        return newest._replace(superseded=tuple(older)) if older else newest

    def answer(self, got: Received, tau: np.ndarray) -> None:
        """Send the torque [N*m] answering ``got``'s measurement to its sender."""
        m = got.measurement
        self._send_seq = (self._send_seq + 1) & 0xFFFF
        raw = self._cmd.encode(self._send_seq, m.seq, m.q, tau)
        try:
            self._sock.sendto(raw, got.sender)
        except OSError as exc:  # e.g. the KRC's port closed (ICMP unreachable): a lost answer
            self._log.warning(f"answer to {got.sender[0]}:{got.sender[1]} not sent: {exc}",
                              throttle_duration_sec=1.0)
            return
        self._turnaround.append(time.monotonic() - got.received)
        self.answered += 1

    def turnaround(self) -> Turnaround:
        """Percentiles of the recent turnarounds (zeros before the first answer)."""
        window = np.asarray(self._turnaround) if self._turnaround else np.zeros(1)
        p50, p99 = nearest_rank(window, (50.0, 99.0))
        return Turnaround(p50=p50, p99=p99, max=float(window.max()))

    def _warn_refusal(self, refusal: Refusal, sender: tuple[str, int], now: float) -> None:
        if now - self._warned.get(refusal.reason, -LOG_PERIOD_S) < LOG_PERIOD_S:
            return
        self._warned[refusal.reason] = now
        self._log.warning(f"datagram from {sender[0]}:{sender[1]} refused ({refusal.reason}): "
                          f"{refusal.detail}; {self.remote.counts[refusal.reason]} so far")

    def _note_state(self, m: Measurement) -> None:
        """The KRC's mode changes, logged once each; leaving COMMAND is a fault."""
        if m.state is self._last_state:
            return
        if m.state is FriState.COMMAND:
            self._log.info("KRC -> COMMAND")
        elif self._last_state is FriState.OFF:  # the link opening: as expected
            self._log.info(f"KRC in {m.state.name} (quality {m.quality.name})")
        else:
            self._log.error(f"KRC -> {m.state.name} (quality {m.quality.name})")
            if self._last_state is FriState.COMMAND:
                self.faults += 1
        self._last_state = m.state
