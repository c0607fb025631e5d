"""saip_common.fri_protocol against friComm.h (FRI 1.0): every field at its offset and size,
the datagram sizes, bytes written with ``struct`` at those offsets read back by the codec, a
round trip, and DatagramError (with its reason) for everything that is not one datagram.

The expected offsets are written out here from the public description of friComm.h
(shared/notes/lwr4plus-and-fri.md), independently of the codec's dtypes.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from saip_common import fri_protocol as fri
from saip_common.fri_protocol import DatagramError, Fault

# (field, offset [bytes], size [bytes]) in order; u16 = 2, u32/i32/float = 4 bytes.
_HEAD = [("head.sendSeqCount", 0, 2), ("head.reflSeqCount", 2, 2),
         ("head.packetSize", 4, 2), ("head.datagramId", 6, 2)]
_KRL = [("krl.realData", 8, 64), ("krl.intData", 72, 64), ("krl.boolData", 136, 2),
        ("krl.fill", 138, 2)]
MSR_FIELDS = [
    *_HEAD, *_KRL,
    ("intf.timestamp", 140, 4), ("intf.state", 144, 2), ("intf.quality", 146, 2),
    ("intf.desiredMsrSampleTime", 148, 4), ("intf.desiredCmdSampleTime", 152, 4),
    ("intf.safetyLimits", 156, 4), ("intf.stat.answerRate", 160, 4),
    ("intf.stat.latency", 164, 4), ("intf.stat.jitter", 168, 4),
    ("intf.stat.missRate", 172, 4), ("intf.stat.missCounter", 176, 4),
    ("robot.power", 180, 2), ("robot.control", 182, 2), ("robot.error", 184, 2),
    ("robot.warning", 186, 2), ("robot.temperature", 188, 28),
    ("data.msrJntPos", 216, 28), ("data.msrCartPos", 244, 48), ("data.cmdJntPos", 292, 28),
    ("data.cmdJntPosFriOffset", 320, 28), ("data.cmdCartPos", 348, 48),
    ("data.cmdCartPosFriOffset", 396, 48), ("data.msrJntTrq", 444, 28),
    ("data.estExtJntTrq", 472, 28), ("data.estExtTcpFT", 500, 24),
    ("data.jacobian", 524, 168), ("data.massMatrix", 692, 196), ("data.gravity", 888, 28),
]
CMD_FIELDS = [
    *_HEAD, *_KRL,
    ("cmd.cmdFlags", 140, 4), ("cmd.jntPos", 144, 28), ("cmd.cartPos", 172, 48),
    ("cmd.addJntTrq", 220, 28), ("cmd.addTcpFT", 248, 24), ("cmd.jntStiffness", 272, 28),
    ("cmd.jntDamping", 300, 28), ("cmd.cartStiffness", 328, 24), ("cmd.cartDamping", 352, 24),
]


def leaves(dtype: np.dtype, offset: int = 0, path: str = "") -> list[tuple[str, int, int]]:
    """(path, offset, size) of every leaf field of a structured dtype, in memory order."""
    out = []
    for name, (sub, off) in dtype.fields.items():
        where = f"{path}.{name}" if path else name
        base = sub.base if sub.subdtype else sub
        if base.names:
            out += leaves(base, offset + off, where)
        else:
            out.append((where, offset + off, sub.itemsize))
    return sorted(out, key=lambda item: item[1])


def get(record: np.void, path: str) -> np.ndarray:
    for part in path.split("."):
        record = record[part]
    return np.asarray(record)


@pytest.mark.parametrize(("dtype", "expected", "size", "fmt"), [
    (fri.MSR_DTYPE, MSR_FIELDS, 916, fri.MSR_FORMAT),
    (fri.CMD_DTYPE, CMD_FIELDS, 376, fri.CMD_FORMAT),
])
def test_every_field_sits_at_its_fricomm_offset_and_size(
    dtype: np.dtype, expected: list[tuple[str, int, int]], size: int, fmt: str,
) -> None:
    assert leaves(dtype) == expected
    assert dtype.itemsize == struct.calcsize(fmt) == size
    # no gaps: the fields tile the datagram
    ends = [offset + width for _, offset, width in expected]
    assert [offset for _, offset, _ in expected[1:]] == ends[:-1] and ends[-1] == size


def test_the_block_sizes_are_fricomms() -> None:
    assert (fri.HEADER.itemsize, fri.KRL.itemsize, fri.STATISTICS.itemsize,
            fri.INTERFACE.itemsize, fri.ROBOT_STATE.itemsize, fri.ROBOT_DATA.itemsize,
            fri.ROBOT_COMMAND.itemsize) == (8, 132, 20, 40, 36, 700, 236)
    assert (fri.MSR_SIZE, fri.CMD_SIZE, fri.MSR_DATAGRAM_ID, fri.CMD_DATAGRAM_ID) == (
        916, 376, 0x2006, 0x1005)


def _struct_code(path: str, width: int) -> str:
    if width == 2:
        return "H"
    if path.endswith(("intData", "missCounter", "cmdFlags")):
        return "i" if path.endswith("intData") else "I"
    return "f"


def _written_with_struct(fields: list[tuple[str, int, int]], size: int,
                         rng: np.random.Generator) -> tuple[bytes, dict[str, np.ndarray]]:
    """A datagram written field by field with struct at the expected offsets (little-endian),
    random values in every field, and the values."""
    buf, values = bytearray(size), {}
    for path, offset, width in fields:
        code = _struct_code(path, width)
        count = width // struct.calcsize(code)
        if code == "f":
            v = rng.normal(0.0, 10.0, count).astype(np.float32)
        else:
            v = rng.integers(0, 2**16 if code == "H" else 2**31, count)
        struct.pack_into(f"<{count}{code}", buf, offset, *v.tolist())
        values[path] = v
    return bytes(buf), values


@pytest.mark.parametrize(("kind", "fields", "size", "datagram_id"), [
    ("msr", MSR_FIELDS, 916, 0x2006), ("cmd", CMD_FIELDS, 376, 0x1005),
])
def test_struct_written_bytes_decode_field_by_field_and_encode_back(
    kind: str, fields: list[tuple[str, int, int]], size: int, datagram_id: int,
) -> None:
    rng = np.random.default_rng(15)
    raw, values = _written_with_struct(fields, size, rng)
    raw = bytearray(raw)
    struct.pack_into("<HH", raw, 4, size, datagram_id)  # a valid datagram's own size and id
    values["head.packetSize"], values["head.datagramId"] = [size], [datagram_id]
    decode = fri.decode_msr if kind == "msr" else fri.decode_cmd
    record = decode(bytes(raw))
    for path, _offset, _width in fields:
        assert np.array_equal(get(record, path).ravel(), np.asarray(values[path]).ravel()), path
    assert record.tobytes() == bytes(raw)  # and the same bytes back out


def test_matrices_are_row_major_as_fricomm_says() -> None:
    record = fri.new_msr()
    jacobian = np.arange(42, dtype=np.float32).reshape(6, 7)
    record["data"]["jacobian"] = jacobian
    raw = record.tobytes()
    assert struct.unpack_from("<42f", raw, 524) == tuple(jacobian.ravel().tolist())
    assert fri.decode_msr(raw)["data"]["jacobian"][1, 0] == 7.0  # J[1][0] = jacobian[1*7+0]


def test_torque_command_round_trip() -> None:
    q = np.linspace(-1.0, 1.0, 7)
    tau = np.array([1.5, -2.25, 3.0, 0.0, -0.5, 0.125, 7.0])
    writer = fri.CmdWriter()
    writer.encode(1, 2, np.ones(7), np.ones(7))  # the buffer is reused: nothing stays behind
    raw = writer.encode(send_seq=70_000, refl_seq=65_535, jnt_pos=q, add_jnt_trq=tau)
    assert len(raw) == 376
    fast = fri.read_cmd(raw)
    assert (fast.send_seq, fast.refl_seq) == (70_000 - 65_536, 65_535)
    assert np.array_equal(fast.add_jnt_trq, tau.astype(np.float32))
    assert not fast.jnt_stiffness.any() and fri.CmdFlags.JNTTRQ in fast.cmd_flags
    back = fri.decode_cmd(raw)
    assert (back["head"]["sendSeqCount"], back["head"]["reflSeqCount"]) == (70_000 - 65_536,
                                                                             65_535)
    flags = fri.CmdFlags(int(back["cmd"]["cmdFlags"]))
    assert flags == (fri.CmdFlags.JNTPOS | fri.CmdFlags.JNTTRQ | fri.CmdFlags.JNTSTIFF
                     | fri.CmdFlags.JNTDAMP)
    assert np.array_equal(back["cmd"]["addJntTrq"], tau.astype(np.float32))
    assert np.array_equal(back["cmd"]["jntPos"], q.astype(np.float32))
    assert not back["cmd"]["jntStiffness"].any()  # pure torque control: zero stiffness


@pytest.mark.parametrize("size", [0, 8, 375, 377, 915, 917, 2000])
def test_a_datagram_of_another_size_is_refused_by_size(size: int) -> None:
    for decode, own in ((fri.decode_msr, 916), (fri.decode_cmd, 376)):
        if size == own:
            continue
        with pytest.raises(DatagramError) as info:
            decode(bytes(size))
        assert info.value.reason is Fault.SIZE and str(size) in str(info.value)


def test_a_command_is_not_a_measurement_and_the_ids_are_checked() -> None:
    msr = fri.new_msr()
    msr["head"]["datagramId"] = 0x2005  # an older FRI version
    with pytest.raises(DatagramError) as info:
        fri.decode_msr(msr.tobytes())
    assert info.value.reason is Fault.DATAGRAM_ID and "0x2005" in str(info.value)
    msr["head"]["datagramId"] = fri.MSR_DATAGRAM_ID
    msr["head"]["packetSize"] = 376
    with pytest.raises(DatagramError) as info:
        fri.decode_msr(msr.tobytes())
    assert info.value.reason is Fault.PACKET_SIZE
    with pytest.raises(DatagramError) as info:
        fri.decode_cmd(fri.new_msr().tobytes()[:376])  # the right size, a measurement's id
    assert info.value.reason is Fault.DATAGRAM_ID


@pytest.mark.parametrize("path", ["intf.timestamp", "intf.stat.jitter", "robot.temperature",
                                  "data.msrJntPos", "data.massMatrix", "data.gravity"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_float_is_refused_and_named(path: str, value: float) -> None:
    record = fri.new_msr()
    target = record
    *parents, leaf = path.split(".")
    for part in parents:
        target = target[part]
    field = target[leaf]
    if field.ndim:
        field.flat[-1] = value
    else:
        target[leaf] = value
    with pytest.raises(DatagramError) as info:
        fri.decode_msr(record.tobytes())
    assert info.value.reason is Fault.NOT_FINITE and leaf in str(info.value)


def test_a_non_finite_torque_is_refused() -> None:
    raw = fri.CmdWriter().encode(1, 1, np.zeros(7), np.array([0, 0, np.nan, 0, 0, 0, 0]))
    for decode in (fri.decode_cmd, fri.read_cmd):
        with pytest.raises(DatagramError) as info:
            decode(raw)
        assert info.value.reason is Fault.NOT_FINITE and "addJntTrq" in str(info.value)


def test_the_measurement_writer_and_reader_agree_with_the_record() -> None:
    rng = np.random.default_rng(1)
    writer = fri.MsrWriter(0.002)
    values = {name: rng.normal(size=where.stop - where.start).astype(np.float32)
              for name, where in fri.DATA_SLICES.items()}
    for name, where in fri.DATA_SLICES.items():
        writer.data[where] = values[name]
    writer.set_interface(65_537, 9, 12.5, fri.FriState.COMMAND, fri.FriQuality.OK, 0.97,
                         2e-4, 3e-5, 0.03, 41, 0x7F)
    raw = writer.tobytes()
    record = fri.decode_msr(raw)
    for name in fri.DATA_SLICES:
        assert np.array_equal(record["data"][name].ravel(), values[name]), name
    assert tuple(record["head"].tolist()) == (1, 9, 916, 0x2006)
    intf = record["intf"]
    assert (float(intf["timestamp"]), int(intf["state"]), int(intf["quality"])) == (12.5, 2, 2)
    assert float(intf["desiredMsrSampleTime"]) == float(intf["desiredCmdSampleTime"]) == (
        pytest.approx(0.002))
    assert int(intf["stat"]["missCounter"]) == 41 and int(record["robot"]["power"]) == 0x7F
    assert int(record["robot"]["control"]) == fri.FriControl.JNT_IMP
    fast = fri.read_msr(raw)
    assert (fast.send_seq, fast.timestamp, fast.state, fast.quality, fast.miss_counter,
            fast.power) == (1, 12.5, 2, 2, 41, 0x7F)
    assert fast.answer_rate == pytest.approx(0.97) and fast.latency == pytest.approx(2e-4)
    assert np.array_equal(fast.msr_jnt_pos, values["msrJntPos"])
    assert np.array_equal(fast.msr_jnt_trq, values["msrJntTrq"])
    for bad in (raw[:-1], raw[:6] + b"\x00\x00" + raw[8:]):
        with pytest.raises(DatagramError):
            fri.read_msr(bad)


def test_integer_fields_may_hold_any_bit_pattern() -> None:
    """NaN bit patterns in integer fields are data, not floats: only float fields are checked."""
    record = fri.new_msr()
    record["krl"]["intData"][:] = -4194304  # 0xFFC00000, a NaN if it were a float
    record["intf"]["stat"]["missCounter"] = 0x7FC00000
    decoded = fri.decode_msr(record.tobytes())
    assert np.all(decoded["krl"]["intData"] == -4194304)
    assert int(decoded["intf"]["stat"]["missCounter"]) == 0x7FC00000
