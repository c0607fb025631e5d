"""The remote side's judgement of each datagram from the KRC, without ROS or sockets.

Per datagram (`RemoteSide.receive`): the sender must be the configured KRC address; the bytes
must be one valid ``tFriMsrData`` (`saip_common.fri_protocol`); its ``sendSeqCount`` must be
newer than the last one accepted (uint16, wrapping: a step of 1..32767 is newer, 0 repeats,
32768..65535 is older). Anything else is a `Refusal`, counted by reason; nothing raises.

What the packet does not carry is derived here:

- the stamp [ns]: the KRC's ``timestamp`` (float32 seconds) anchors a session, rounded to the
  sample time; from there the stamp advances by exactly one sample time per sequence step, so
  stamps are exact integers however long the run (float32 seconds lose the millisecond after
  ~2 h). A datagram that breaks the stream — a timestamp more than `RESYNC_S` away from that
  count (the KRC restarted, the simulator was reset), another sample time, or a step ahead of
  more than `RESYNC_RUN` sequence numbers — is taken only once the next datagram follows it
  (sequence + 1): alone it is refused (``unconfirmed_session``), so one stray or forged
  datagram from the KRC's address cannot cut the stream it does not belong to; confirmed, it
  counts as ``resynced`` instead, and the follower starts a new session (a jump in time or
  sample time) or goes on across the gap (a long gap with a timestamp that agrees).
  `RESYNC_RUN` consecutive datagrams that look old but follow each other (the KRC's counter
  restarted) start one too. Float32 seconds resolve 1 s up to 2^23 s (97 days of KRC time);
  beyond, the agreement within `RESYNC_S` no longer holds reliably (not handled);
- the joint velocity [rad/s]: FRI 1.0 measures positions only, so q̇ is the backward
  difference of the last two accepted positions over the sample times between them. The
  first datagram of a session has no velocity (``qd`` None): the node does not publish it.
"""

from __future__ import annotations

import socket
from collections import Counter
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from saip_common import fri_protocol as fri
from saip_common.fri_protocol import DatagramError, FriQuality, FriState
from saip_common.schema import ParameterError

Array = NDArray[np.float64]
RESYNC_S = 1.0  # [s] timestamp vs counted stamp beyond which a new session starts
# consecutive old-looking but successive datagrams that restart the session; also the longest
# step ahead taken without the next datagram's confirmation
RESYNC_RUN = 10
# [s] timestamps at or above are refused: stamps are int32 seconds (2^31 s), and a session's
# counted stamp may run RESYNC_S ahead of its timestamp
MAX_TIMESTAMP_S = 2.0**30
_NEWER = 0x8000  # sequence steps below this are newer (half the uint16 range)
_STATES = {s.value: s for s in FriState}  # an unknown state reads as OFF
_QUALITIES = {q.value: q for q in FriQuality}  # an unknown quality reads as UNACCEPTABLE


class Refusal(NamedTuple):
    """A datagram not used: ``reason`` is its counter's name, ``detail`` says more."""

    reason: str
    detail: str


class Measurement(NamedTuple):
    """One accepted measurement datagram, in the units ROS uses (float64, s, ns)."""

    stamp_ns: int
    seq: int  # its sendSeqCount, to reflect in the answer
    q: Array  # msrJntPos [rad]
    qd: Array | None  # backward difference [rad/s]; None for a session's first datagram
    tau_msr: Array  # msrJntTrq [N*m]
    state: FriState
    quality: FriQuality
    braking: bool  # drives off (robot.power == 0)
    answer_rate: float
    latency: float  # [s], the KRC's mean over its last 100 packets
    jitter: float  # [s]
    miss_rate: float
    miss_counter: int
    cmd_sample_time: float  # desiredCmdSampleTime [s]: the answer's deadline
    new_session: bool


class RemoteSide:
    """Accepts the KRC's measurement stream, datagram by datagram (see the module docstring)."""

    def __init__(self, krc_host: str, krc_port: int = 0) -> None:
        try:
            self.krc_address = socket.gethostbyname(krc_host)
        except OSError as exc:
            raise ParameterError("krc_host", krc_host, f"not a resolvable host: {exc}") from exc
        self.krc_port = krc_port  # 0: any port of krc_address
        self.counts: Counter[str] = Counter()
        self._last_seq: int | None = None
        self._stale_seq: int | None = None
        self._stale_run = 0
        self._candidate: tuple[int, int] | None = None  # (seq, period) of a refused break
        self._anchor_ns = 0
        self._count = 0  # sequence steps since the session's anchor
        self._period_ns = 0
        self._q: Array | None = None

    def receive(self, raw: bytes, sender: tuple[str, int]) -> Measurement | Refusal:
        """Judge one datagram received from ``sender`` (address, port)."""
        if sender[0] != self.krc_address or (self.krc_port and sender[1] != self.krc_port):
            return self._refuse("foreign_sender", f"from {sender[0]}:{sender[1]}, the KRC is "
                                f"{self.krc_address}:{self.krc_port or 'any'}")
        try:
            msr = fri.read_msr(raw)
        except DatagramError as exc:
            return self._refuse(exc.reason.value, exc.detail)
        period_ns = round(msr.desired_msr_sample_time * 1e6) * 1000  # whole µs
        if period_ns <= 0 or msr.desired_cmd_sample_time <= 0.0:
            return self._refuse("bad_sample_time", f"desiredMsrSampleTime "
                                f"{msr.desired_msr_sample_time} s, desiredCmdSampleTime "
                                f"{msr.desired_cmd_sample_time} s")
        seq = msr.send_seq
        if not 0.0 <= msr.timestamp < MAX_TIMESTAMP_S:
            return self._refuse("bad_timestamp", f"timestamp {msr.timestamp} s, not in "
                                f"[0, {MAX_TIMESTAMP_S:.0f}) s")
        timestamp_ns = round(msr.timestamp * 1e9)
        placed = self._place(seq, timestamp_ns, period_ns)
        if isinstance(placed, Refusal):
            return placed
        new_session, step = placed
        q = msr.msr_jnt_pos
        if new_session:
            self.counts["sessions"] += 1
            self._period_ns = period_ns
            self._anchor_ns = round(timestamp_ns / period_ns) * period_ns
            self._count = 0
            qd = None
        else:  # a step within the session: there is a previous position
            qd = (q - self._q) / (step * period_ns * 1e-9)  # type: ignore[operator]
        self._last_seq, self._q = seq, q
        self.counts["accepted"] += 1
        return Measurement(
            stamp_ns=self._anchor_ns + self._count * period_ns, seq=seq, q=q, qd=qd,
            tau_msr=msr.msr_jnt_trq, state=_STATES.get(msr.state, FriState.OFF),
            quality=_QUALITIES.get(msr.quality, FriQuality.UNACCEPTABLE),
            braking=msr.power == 0, answer_rate=msr.answer_rate, latency=msr.latency,
            jitter=msr.jitter, miss_rate=msr.miss_rate, miss_counter=msr.miss_counter,
            cmd_sample_time=msr.desired_cmd_sample_time, new_session=new_session)

    def _place(self, seq: int, timestamp_ns: int, period_ns: int
               ) -> tuple[bool, int | None] | Refusal:
        """Where a valid datagram falls in the stream (module docstring): (new session, its
        sequence step from the last accepted), or why it is refused."""
        step = None if self._last_seq is None else (seq - self._last_seq) & 0xFFFF
        new_session = step is None
        if not new_session and period_ns == self._period_ns and (step == 0 or step >= _NEWER):
            successive = (self._stale_seq is not None
                          and (seq - self._stale_seq) & 0xFFFF == 1)
            self._stale_run = self._stale_run + 1 if successive else 1
            self._stale_seq = seq
            if self._stale_run < RESYNC_RUN:
                return self._refuse("repeated_sequence" if step == 0 else "old_sequence",
                                    f"sendSeqCount {seq} after {self._last_seq}")
            new_session = True
        self._stale_seq, self._stale_run = None, 0
        if step is not None and not new_session:
            counted_ns = self._anchor_ns + (self._count + step) * period_ns
            continues = (period_ns == self._period_ns
                         and abs(counted_ns - timestamp_ns) <= RESYNC_S * 1e9)
            confirmed = False
            if not continues or step > RESYNC_RUN:
                candidate = self._candidate
                if not (candidate is not None and (seq - candidate[0]) & 0xFFFF == 1
                        and period_ns == candidate[1]):
                    self._candidate = (seq, period_ns)
                    return self._refuse("unconfirmed_session", f"sendSeqCount {seq} after "
                                        f"{self._last_seq}, timestamp {timestamp_ns * 1e-9} s: "
                                        "taken once the next datagram follows it")
                # the datagram before was the stream's, not a stray: no refusal after all
                confirmed = True
                self.counts["unconfirmed_session"] -= 1
                self.counts["resynced"] += 1
                new_session = not continues
            if not new_session:  # a long gap's stamps and velocity go on across it
                self._count += step
                self.counts["lost"] += step - 1 - confirmed  # the one before was received
        self._candidate = None
        return new_session, step

    def _refuse(self, reason: str, detail: str) -> Refusal:
        self.counts[reason] += 1
        return Refusal(reason, detail)
