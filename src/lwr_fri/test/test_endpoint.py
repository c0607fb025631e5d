"""FriEndpoint over loopback sockets, without ROS: a queue drained to its newest measurement
(the older ones handed along), answers to the sender, refusals logged once per reason and
second, the KRC's mode changes (leaving COMMAND is a fault), and a receive buffer that holds a
second's stall."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import numpy as np
import pytest

from lwr_fri import endpoint as endpoint_module
from lwr_fri.endpoint import RECEIVE_BUFFER_BYTES, FriEndpoint
from saip_common import fri_protocol as fri
from saip_common.fri_protocol import FriState
from saip_common.schema import ParameterError

WAIT_S = 2.0  # generous: loopback datagrams arrive within microseconds


def datagram(seq: int, state: FriState = FriState.COMMAND) -> bytes:
    """A valid measurement of cycle ``seq`` (1 ms apart), positions moving 1 mrad a cycle."""
    record = fri.new_msr()
    record["head"]["sendSeqCount"] = seq
    intf = record["intf"]
    intf["timestamp"], intf["state"], intf["quality"] = seq * 0.001, state, 3
    intf["desiredMsrSampleTime"] = intf["desiredCmdSampleTime"] = 0.001
    record["data"]["msrJntPos"] = np.full(7, 0.001 * seq)
    return record.tobytes()


class Log:
    """Collects what the endpoint logs, by level."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, message: str, **_: object) -> None:
        self.lines.append(("info", message))

    def warning(self, message: str, **_: object) -> None:
        self.lines.append(("warning", message))

    def error(self, message: str, **_: object) -> None:
        self.lines.append(("error", message))


@pytest.fixture
def krc() -> Iterator[socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(WAIT_S)
    yield sock
    sock.close()


@pytest.fixture
def log() -> Log:
    return Log()


@pytest.fixture
def endpoint(krc: socket.socket, log: Log) -> Iterator[FriEndpoint]:
    e = FriEndpoint("127.0.0.1", 0, "127.0.0.1", krc.getsockname()[1], log)
    yield e
    e.close()


def test_a_queue_is_answered_at_its_newest_and_hands_the_older_measurements_along(
    endpoint: FriEndpoint, krc: socket.socket, log: Log,
) -> None:
    # Over loopback a datagram is in the receiving socket's queue when sendto returns, so the
    # four are queued before the endpoint reads: one receive drains them all.
    for k in range(1, 5):  # a session's first (no velocity), then three with one
        krc.sendto(datagram(k), endpoint.local_address)
    got = endpoint.receive(WAIT_S)
    assert got is not None and got.measurement.seq == 4
    assert [m.seq for m in got.superseded] == [2, 3]  # never the first: it has no velocity
    assert endpoint.superseded == 2 and endpoint.remote.counts["accepted"] == 4
    endpoint.answer(got, np.arange(7.0))
    answer = fri.decode_cmd(krc.recv(65536))
    assert int(answer["head"]["reflSeqCount"]) == 4
    assert np.array_equal(answer["cmd"]["addJntTrq"], np.arange(7.0, dtype=np.float32))
    assert endpoint.answered == 1
    turnaround = endpoint.turnaround()  # of the one answer: read -> sent
    assert 0.0 < turnaround.p50 == turnaround.p99 == turnaround.max < WAIT_S
    assert ("info", "KRC -> COMMAND") in log.lines


def test_refusals_are_logged_once_per_reason_and_second_and_leaving_command_is_a_fault(
    endpoint: FriEndpoint, krc: socket.socket, log: Log,
) -> None:
    good = datagram(1)
    for raw in (good[:-4], good[:-4], good[:-4]):
        krc.sendto(raw, endpoint.local_address)
    krc.sendto(good, endpoint.local_address)
    got = endpoint.receive(WAIT_S)  # all four queued (above): the refused ones judged first
    assert got is not None and got.measurement.seq == 1
    assert endpoint.remote.counts["wrong_size"] == 3
    assert sum("refused (wrong_size)" in line for _, line in log.lines) == 1
    krc.sendto(datagram(2, FriState.MONITOR), endpoint.local_address)
    got = endpoint.receive(WAIT_S)
    assert got is not None and got.measurement.state is FriState.MONITOR
    assert endpoint.faults == 1
    assert ("error", "KRC -> MONITOR (quality PERFECT)") in log.lines


def test_a_port_in_use_is_refused_with_its_reason(endpoint: FriEndpoint, log: Log) -> None:
    host, port = endpoint.local_address
    with pytest.raises(ParameterError, match="cannot bind"):
        FriEndpoint(host, port, "127.0.0.1", 0, log)


def rmem_max() -> int:
    with open("/proc/sys/net/core/rmem_max") as f:
        return int(f.read())


@pytest.mark.skipif(rmem_max() < RECEIVE_BUFFER_BYTES,
                    reason="net.core.rmem_max caps the receive buffer here")
def test_a_stall_of_a_second_loses_no_measurement(endpoint: FriEndpoint, krc: socket.socket,
                                                  log: Log) -> None:
    """A second of 1 kHz measurements queued while the remote side does not read (at
    Linux's default buffer, 92 would remain): every one is judged once it reads again."""
    for k in range(1, 1001):
        krc.sendto(datagram(k), endpoint.local_address)
    seen = []
    while (got := endpoint.receive(0.0)) is not None:
        seen += [m.seq for m in got.superseded] + [got.measurement.seq]
    assert seen == list(range(2, 1001))  # the session's first has no velocity: not handed on
    assert endpoint.remote.counts["accepted"] == 1000
    assert not any(level == "warning" for level, _ in log.lines)


def test_a_capped_receive_buffer_is_warned_about_with_the_fix(
    krc: socket.socket, log: Log, monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(endpoint_module, "RECEIVE_BUFFER_BYTES", rmem_max() + 4096)
    e = FriEndpoint("127.0.0.1", 0, "127.0.0.1", krc.getsockname()[1], log)
    e.close()
    (warning,) = [m for level, m in log.lines if level == "warning"]
    assert "net.core.rmem_max" in warning and f"{rmem_max() + 4096}" in warning
