"""RemoteSide, datagram by datagram: stamps, velocities, and every hostile datagram refused by
reason without disturbing the stream (no ROS, no sockets)."""

from __future__ import annotations

import numpy as np
import pytest

from lwr_fri.remote import RESYNC_RUN, Measurement, Refusal, RemoteSide
from saip_common import fri_protocol as fri
from saip_common.fri_protocol import FriQuality, FriState
from saip_common.schema import ParameterError

KRC = ("127.0.0.1", 49939)
PERIOD = 0.001
Q0 = np.array([0.1, -0.2, 0.3, 1.9, -0.5, -1.2, 0.7])


def datagram(seq: int, t: float, q: np.ndarray = Q0, **intf: float) -> bytes:
    record = fri.new_msr()
    record["head"]["sendSeqCount"] = seq & 0xFFFF
    record["intf"]["timestamp"] = t
    record["intf"]["desiredMsrSampleTime"] = record["intf"]["desiredCmdSampleTime"] = PERIOD
    record["intf"]["state"] = FriState.COMMAND
    record["intf"]["quality"] = FriQuality.PERFECT
    for name, value in intf.items():
        record["intf"][name] = value
    record["robot"]["power"] = 0x7F
    record["data"]["msrJntPos"] = q
    record["data"]["msrJntTrq"] = -q
    return record.tobytes()


def q_at(k: int) -> np.ndarray:
    """Positions moving at 0.5 rad/s on every joint (exact in float32 steps of 2^-11)."""
    return (Q0 + 0.5 * k * PERIOD).astype(np.float32).astype(float)


def accepted(side: RemoteSide, raw: bytes, sender: tuple[str, int] = KRC) -> Measurement:
    verdict = side.receive(raw, sender)
    assert isinstance(verdict, Measurement), verdict
    return verdict


def refused(side: RemoteSide, raw: bytes, reason: str,
            sender: tuple[str, int] = KRC) -> Refusal:
    verdict = side.receive(raw, sender)
    assert isinstance(verdict, Refusal) and verdict.reason == reason, verdict
    return verdict


def test_a_stream_gives_exact_stamps_and_backward_difference_velocities() -> None:
    side = RemoteSide("127.0.0.1")
    first = accepted(side, datagram(1, 2.0, q_at(0)))
    assert first.new_session and first.qd is None and first.stamp_ns == 2_000_000_000
    for k in range(1, 5):
        m = accepted(side, datagram(1 + k, 2.0 + k * PERIOD, q_at(k)))
        assert m.stamp_ns == 2_000_000_000 + k * 1_000_000 and not m.new_session
        np.testing.assert_allclose(m.qd, (q_at(k) - q_at(k - 1)) / PERIOD, rtol=1e-12)
        assert m.state is FriState.COMMAND and m.quality is FriQuality.PERFECT
        assert not m.braking
    assert np.array_equal(m.tau_msr, -q_at(4))
    assert side.counts["accepted"] == 5 and side.counts["sessions"] == 1


def test_stamps_stay_exact_where_float32_seconds_do_not() -> None:
    """After ~4.6 h a float32 timestamp no longer resolves a millisecond; the stamp does."""
    side = RemoteSide("127.0.0.1")
    t0 = 16_384.0  # float32 spacing here: ~2 ms
    accepted(side, datagram(7, t0))
    for k in range(1, 2000):
        m = accepted(side, datagram(7 + k, np.float32(t0 + k * PERIOD)))
    assert m.stamp_ns == 16_384_000_000_000 + 1999 * 1_000_000
    assert side.counts["sessions"] == 1


def test_the_sequence_counter_wraps() -> None:
    side = RemoteSide("127.0.0.1")
    accepted(side, datagram(65_534, 1.0))
    for k, seq in enumerate((65_535, 0, 1), start=1):
        assert accepted(side, datagram(seq, 1.0 + k * PERIOD)).stamp_ns == 1_000_000_000 + (
            k * 1_000_000)
    assert side.counts["lost"] == 0


def test_lost_datagrams_are_counted_and_the_velocity_spans_the_gap() -> None:
    side = RemoteSide("127.0.0.1")
    accepted(side, datagram(10, 0.0, q_at(0)))
    m = accepted(side, datagram(14, 4 * PERIOD, q_at(4)))
    assert side.counts["lost"] == 3 and m.stamp_ns == 4_000_000
    np.testing.assert_allclose(m.qd, (q_at(4) - q_at(0)) / (4 * PERIOD), rtol=1e-12)


@pytest.mark.parametrize(("sender", "krc_port"), [(("127.0.0.2", 49939), 0),
                                                  (("10.0.0.5", 49939), 0),
                                                  (("127.0.0.1", 50000), 49939)])
def test_a_foreign_sender_is_ignored_and_counted(sender: tuple[str, int], krc_port: int) -> None:
    side = RemoteSide("localhost", krc_port)
    accepted(side, datagram(1, 0.0, q_at(0)))
    refused(side, datagram(2, PERIOD, q_at(50)), "foreign_sender", sender)
    m = accepted(side, datagram(2, PERIOD, q_at(1)))  # the stream goes on as if it never came
    np.testing.assert_allclose(m.qd, (q_at(1) - q_at(0)) / PERIOD, rtol=1e-12)
    assert side.counts["foreign_sender"] == 1


def _nan_in(raw: bytes, offset: int) -> bytes:
    buf = bytearray(raw)
    buf[offset:offset + 4] = np.float32(np.nan).tobytes()
    return bytes(buf)


@pytest.mark.parametrize(("mangle", "reason"), [
    (lambda raw: raw[:-1], "wrong_size"),
    (lambda raw: raw + b"\x00", "wrong_size"),
    (lambda raw: raw[:376], "wrong_size"),
    (lambda raw: raw[:6] + b"\x05\x10" + raw[8:], "wrong_datagram_id"),
    (lambda raw: raw[:4] + b"\x00\x01" + raw[6:], "wrong_packet_size"),
    (lambda raw: _nan_in(raw, 216), "not_finite"),  # msrJntPos[0]
    (lambda raw: _nan_in(raw, 140), "not_finite"),  # timestamp
    (lambda raw: _nan_in(raw, 888), "not_finite"),  # gravity[0]
])
def test_bad_datagrams_are_refused_by_reason_and_leave_the_stream_alone(mangle, reason) -> None:
    side = RemoteSide("127.0.0.1")
    accepted(side, datagram(1, 0.0, q_at(0)))
    refused(side, mangle(datagram(2, PERIOD, q_at(1))), reason)
    m = accepted(side, datagram(3, 2 * PERIOD, q_at(2)))
    np.testing.assert_allclose(m.qd, (q_at(2) - q_at(0)) / (2 * PERIOD), rtol=1e-12)
    assert side.counts[reason] == 1 and side.counts["accepted"] == 2


def test_a_zero_sample_time_is_refused() -> None:
    side = RemoteSide("127.0.0.1")
    refused(side, datagram(1, 0.0, desiredMsrSampleTime=0.0), "bad_sample_time")


def test_repeated_and_older_sequence_numbers_are_refused() -> None:
    side = RemoteSide("127.0.0.1")
    for k in range(5):
        accepted(side, datagram(100 + k, k * PERIOD, q_at(k)))
    refused(side, datagram(104, 4 * PERIOD, q_at(9)), "repeated_sequence")
    refused(side, datagram(102, 2 * PERIOD, q_at(9)), "old_sequence")
    refused(side, datagram(104 - 0x8000, 0.0, q_at(9)), "old_sequence")  # half the range back
    m = accepted(side, datagram(105, 5 * PERIOD, q_at(5)))
    np.testing.assert_allclose(m.qd, (q_at(5) - q_at(4)) / PERIOD, rtol=1e-12)
    assert side.counts["repeated_sequence"] == 1 and side.counts["old_sequence"] == 2


def test_a_restarted_krc_counter_starts_a_new_session_after_a_run_of_successive_datagrams(
) -> None:
    side = RemoteSide("127.0.0.1")
    for k in range(3):
        accepted(side, datagram(30_000 + k, k * PERIOD))
    for k in range(RESYNC_RUN - 1):  # counting from 0 again: looks old
        refused(side, datagram(k, 10.0 + k * PERIOD), "old_sequence")
    m = accepted(side, datagram(RESYNC_RUN - 1, 10.0 + (RESYNC_RUN - 1) * PERIOD))
    assert m.new_session and m.qd is None and m.stamp_ns == 10_000_000_000 + (
        RESYNC_RUN - 1) * 1_000_000
    assert side.counts["sessions"] == 2


def test_a_replayed_burst_of_old_datagrams_does_not_resync() -> None:
    """Old datagrams that do not follow each other never add up to a new session."""
    side = RemoteSide("127.0.0.1")
    for k in range(50):
        accepted(side, datagram(1000 + k, k * PERIOD))
    for k in range(3 * RESYNC_RUN):
        refused(side, datagram(1000 + (k * 7) % 40, 0.0), "old_sequence")
    assert side.counts["sessions"] == 1


def test_a_timestamp_jump_starts_a_new_session_once_the_next_datagram_follows_it() -> None:
    """lwr_sim's ~/reset puts its clock back to 0 while its sequence counter goes on: the first
    datagram after it waits for the next one to confirm it, which starts the session."""
    side = RemoteSide("127.0.0.1")
    for k in range(3):
        accepted(side, datagram(1 + k, 5.0 + k * PERIOD))
    refused(side, datagram(4, 0.0), "unconfirmed_session")
    m = accepted(side, datagram(5, PERIOD))
    assert m.new_session and m.qd is None and m.stamp_ns == 1_000_000
    assert accepted(side, datagram(6, 2 * PERIOD)).stamp_ns == 2_000_000
    assert side.counts["sessions"] == 2 and side.counts["resynced"] == 1
    assert side.counts["unconfirmed_session"] == 0  # confirmed: not a refusal after all


@pytest.mark.parametrize("forged", [
    datagram(7, 60.0),  # the right sequence, a timestamp a minute ahead
    datagram(500, 0.5),  # a consistent timestamp, 494 sequence numbers ahead
    datagram(7, 0.006, desiredMsrSampleTime=0.002),  # another sample time
])
def test_one_datagram_that_breaks_the_stream_does_not_cut_it(forged: bytes) -> None:
    """A stray or forged datagram from the KRC's address (any port when krc_port is 0) is
    refused alone; the stream it does not belong to goes on as if it had not come."""
    side = RemoteSide("127.0.0.1")
    for k in range(6):
        accepted(side, datagram(1 + k, k * PERIOD, q_at(k)))
    refused(side, forged, "unconfirmed_session")
    m = accepted(side, datagram(7, 6 * PERIOD, q_at(6)))
    assert not m.new_session and m.stamp_ns == 6_000_000
    np.testing.assert_allclose(m.qd, (q_at(6) - q_at(5)) / PERIOD, rtol=1e-12)
    assert side.counts["sessions"] == 1 and side.counts["lost"] == 0


def test_a_long_gap_goes_on_once_confirmed() -> None:
    """More than RESYNC_RUN datagrams lost, the timestamps agreeing with the count: the first
    after the gap waits for the next, which continues the session across the gap (exact
    stamps, the velocity over the gap)."""
    side = RemoteSide("127.0.0.1")
    for k in range(3):
        accepted(side, datagram(1 + k, k * PERIOD, q_at(k)))
    far = 3 + RESYNC_RUN + 1  # seq 4 .. far - 1 lost
    refused(side, datagram(far, (far - 1) * PERIOD, q_at(far - 1)), "unconfirmed_session")
    m = accepted(side, datagram(far + 1, far * PERIOD, q_at(far)))
    assert not m.new_session and m.stamp_ns == far * 1_000_000
    np.testing.assert_allclose(m.qd, (q_at(far) - q_at(2)) / ((far - 2) * PERIOD), rtol=1e-12)
    assert side.counts["lost"] == far - 4 and side.counts["sessions"] == 1
    assert side.counts["resynced"] == 1 and side.counts["unconfirmed_session"] == 0


@pytest.mark.parametrize("timestamp", [-0.001, 3e9, 1e38])
def test_a_timestamp_a_stamp_cannot_hold_is_refused(timestamp: float) -> None:
    """Stamps are int32 seconds: a timestamp outside [0, 2^30) s would make the stamp of the
    joint state it gives unpublishable; refused, and the stream goes on."""
    side = RemoteSide("127.0.0.1")
    accepted(side, datagram(1, 0.0, q_at(0)))
    refused(side, datagram(2, timestamp), "bad_timestamp")
    refused(side, datagram(3, timestamp), "bad_timestamp")
    m = accepted(side, datagram(2, PERIOD, q_at(1)))
    assert not m.new_session and m.stamp_ns == 1_000_000


def test_an_unknown_quality_reads_as_unacceptable() -> None:
    side = RemoteSide("127.0.0.1")
    assert accepted(side, datagram(1, 0.0, quality=7)).quality is FriQuality.UNACCEPTABLE
    assert accepted(side, datagram(2, PERIOD, quality=2)).quality is FriQuality.OK


def test_an_unresolvable_krc_host_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError) as info:
        RemoteSide("no-such-host.invalid")
    assert info.value.name == "krc_host"
