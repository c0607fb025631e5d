"""saip_common.cdr against rclpy: the same bytes as rmw_fastrtps, the same fields back, and
CdrError (nothing else) for bytes that are not a message.

rclpy's ``serialize_message`` leaves the alignment padding uninitialised and appends its size
estimate's slack, so its output is compared outside the padding and up to the data's length;
`reference` (written from the XCDR1 rules, independently of the codec) says where the padding
is. The bytes a subscription takes raw (the wire payload) have the data's exact length.
"""

from __future__ import annotations

import os
import struct
import time
from array import array
from collections.abc import Callable, Iterator, Sequence

import numpy as np
import pytest
from cdr_reference import outside, reference_message
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from saip_common import cdr
from saip_common.cdr import (
    CdrError,
    JointStateDecoder,
    JointStateEncoder,
    StampedEncoder,
    TorqueCommandDecoder,
    TorqueCommandEncoder,
    decode_joint_state,
    decode_torque_command,
)
from saip_msgs.msg import ContactStatus, SaipState, TorqueCommand
from support.rosproc import GraphProbe

SETTINGS = settings(derandomize=True, max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
Decode = Callable[[bytes], tuple]
LWR = tuple(f"lwr_arm_{i}_joint" for i in range(7))

# ROS strings are C strings of UTF-8: no NUL inside, no lone surrogates.
text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
               max_size=12)
names = st.lists(text, max_size=10)
# Any 64-bit pattern (NaNs with payloads, ±Inf, -0.0, subnormals), compared as bytes.
special = [struct.unpack("<Q", struct.pack("<d", x))[0]
           for x in (float("nan"), float("inf"), -float("inf"), -0.0, 5e-324)]
double_bits = st.one_of(st.sampled_from(special), st.integers(0, 2**64 - 1))
doubles = st.lists(double_bits, max_size=10).map(
    lambda bits: np.array(bits, dtype=np.uint64).view(np.float64))
sec = st.one_of(st.sampled_from([-(2**31), 2**31 - 1, 0]), st.integers(-(2**31), 2**31 - 1))
nanosec = st.one_of(st.sampled_from([0, 2**32 - 1]), st.integers(0, 2**32 - 1))


def reference(frame_id: str, name: Sequence[str], arrays: Sequence[np.ndarray], stamp_sec: int,
              stamp_nanosec: int) -> tuple[bytes, set[int]]:
    """The message as XCDR1 states it, padding zero; and the padding's indices."""
    out, pads = bytearray(b"\x00\x01\x00\x00" + struct.pack("<iI", stamp_sec, stamp_nanosec)), set()

    def align(size: int) -> None:
        while (len(out) - 4) % size:
            pads.add(len(out))
            out.append(0)

    def string(s: str) -> None:
        align(4)
        data = s.encode()
        out.extend(struct.pack("<I", len(data) + 1) + data + b"\x00")

    string(frame_id)
    align(4)
    out.extend(struct.pack("<I", len(name)))
    for n in name:
        string(n)
    for values in arrays:
        align(4)
        out.extend(struct.pack("<I", len(values)))
        if len(values):
            align(8)
            out.extend(np.asarray(values, "<f8").tobytes())
    return bytes(out), pads


def joint_state(frame_id: str, name: Sequence[str], position: np.ndarray, velocity: np.ndarray,
                effort: np.ndarray, stamp_sec: int, stamp_nanosec: int) -> JointState:
    """The rclpy message; arrays are handed over as array('d') so that every bit survives."""
    msg = JointState(name=list(name), position=array("d", position.tobytes()),
                     velocity=array("d", velocity.tobytes()), effort=array("d", effort.tobytes()))
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp_sec, stamp_nanosec
    return msg


def torque_command(frame_id: str, name: Sequence[str], effort: np.ndarray, stamp_sec: int,
                   stamp_nanosec: int) -> TorqueCommand:
    """The rclpy message, as `joint_state`."""
    msg = TorqueCommand(name=list(name), effort=array("d", effort.tobytes()))
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp_sec, stamp_nanosec
    return msg


def same_bits(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> bool:
    """Equal as float64 bit patterns (NaN == NaN of the same payload)."""
    return np.asarray(a, "<f8").tobytes() == np.asarray(b, "<f8").tobytes()


def fields(msg: JointState | TorqueCommand) -> tuple:
    """An rclpy message's stamp, frame_id, names and arrays (as bytes), to compare two."""
    arrays = ("effort",) if isinstance(msg, TorqueCommand) else ("position", "velocity", "effort")
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, tuple(msg.name),
            *(np.asarray(getattr(msg, a), "<f8").tobytes() for a in arrays))


def assert_view_is(view: cdr.JointStateView, msg: JointState) -> None:
    assert (view.sec, view.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert view.frame_id == msg.header.frame_id
    assert view.name == tuple(msg.name)
    for field in ("position", "velocity", "effort"):
        assert same_bits(getattr(view, field), getattr(msg, field)), field


def assert_command_is(view: cdr.TorqueCommandView, msg: TorqueCommand) -> None:
    assert (view.sec, view.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert (view.frame_id, view.name) == (msg.header.frame_id, tuple(msg.name))
    assert same_bits(view.effort, msg.effort)


def joint_state_parts(draw: st.DrawFn, n: int | None = None) -> tuple:
    """(frame_id, names, position, velocity, effort, sec, nanosec); n values each if given."""
    name = draw(names) if n is None else draw(st.lists(text, min_size=n, max_size=n))
    sized = doubles if n is None else st.lists(double_bits, min_size=n, max_size=n).map(
        lambda bits: np.array(bits, dtype=np.uint64).view(np.float64))
    return (draw(text), name, draw(sized), draw(sized), draw(sized), draw(sec), draw(nanosec))


@st.composite
def any_joint_state(draw: st.DrawFn) -> tuple:
    """Independent lengths 0..10 of names and of each array, as a message in the wild has."""
    return joint_state_parts(draw)


@st.composite
def uniform_joint_state(draw: st.DrawFn) -> tuple:
    """One value per joint in each array: what the encoder writes."""
    return joint_state_parts(draw, draw(st.integers(0, 10)))


# --- the encoder: rclpy's bytes ---------------------------------------------------------------

@SETTINGS
@given(any_joint_state())
def test_reference_layout_is_rclpys(parts: tuple) -> None:
    """The oracle itself: rclpy's bytes outside the padding, for any lengths."""
    frame_id, name, p, v, e, s, ns = parts
    ref, pads = reference(frame_id, name, (p, v, e), s, ns)
    theirs = serialize_message(joint_state(*parts))
    assert len(theirs) >= len(ref)
    assert outside(theirs, pads, len(ref)) == ref


@SETTINGS
@given(uniform_joint_state())
def test_joint_state_encoder_writes_rclpys_bytes(parts: tuple) -> None:
    frame_id, name, p, v, e, s, ns = parts
    ref, pads = reference(frame_id, name, (p, v, e), s, ns)
    encoder = JointStateEncoder(name, frame_id)
    mine = encoder.encode(s, ns, p, v, e)
    assert mine == ref  # padding zero, nothing after the data
    assert outside(serialize_message(joint_state(*parts)), pads, len(ref)) == mine
    assert encoder.encode(s, ns, p, v, e) == mine  # reusing the buffer changes nothing


@SETTINGS
@given(uniform_joint_state())
def test_torque_command_encoder_writes_rclpys_bytes(parts: tuple) -> None:
    frame_id, name, _, _, effort, s, ns = parts
    ref, pads = reference(frame_id, name, (effort,), s, ns)
    mine = TorqueCommandEncoder(name, frame_id).encode(s, ns, effort)
    assert mine == ref
    msg = torque_command(frame_id, name, effort, s, ns)
    assert outside(serialize_message(msg), pads, len(ref)) == mine


@SETTINGS
@given(uniform_joint_state())
def test_header_stamp_is_read_from_rclpys_bytes_of_any_stamped_message(parts: tuple) -> None:
    *_, s, ns = parts
    expected = s * 1_000_000_000 + ns
    assert cdr.header_stamp_ns(serialize_message(joint_state(*parts))) == expected
    state = SaipState()
    state.header.stamp.sec, state.header.stamp.nanosec = s, ns
    assert cdr.header_stamp_ns(serialize_message(state)) == expected


def test_header_stamp_of_bytes_that_hold_none_is_refused() -> None:
    none = np.zeros(0)
    whole = serialize_message(joint_state("", [], none, none, none, 1, 2))
    with pytest.raises(CdrError, match="too short"):
        cdr.header_stamp_ns(whole[:8])
    with pytest.raises(CdrError, match="big-endian"):
        cdr.header_stamp_ns(b"\x00\x00" + whole[2:])


def test_encoder_writes_each_cycle_over_the_last() -> None:
    encoder = JointStateEncoder(LWR, "world")
    first = encoder.encode(1, 2, np.ones(7), np.zeros(7), np.full(7, 3.0))
    second = encoder.encode(-5, 7, [0.5] * 7, np.arange(7.0), -np.arange(7.0))
    assert first != second
    msg = deserialize_message(second, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (-5, 7, "world")
    assert list(msg.velocity) == list(range(7)) and list(msg.position) == [0.5] * 7


def test_encoder_refuses_wrong_sizes_and_stamps_it_cannot_write() -> None:
    encoder = JointStateEncoder(LWR)
    with pytest.raises(ValueError, match="1 values for 7 joints"):
        encoder.encode(0, 0, np.zeros(7), np.zeros(7), [1.0])  # numpy would broadcast it
    with pytest.raises(ValueError, match="stamp"):
        encoder.encode(2**31, 0, np.zeros(7), np.zeros(7), np.zeros(7))
    with pytest.raises(ValueError, match="stamp"):
        TorqueCommandEncoder(LWR).encode(0, -1, np.zeros(7))


# --- StampedEncoder: a layout read from the message class -------------------------------------

def leaves(msg: object) -> list[tuple[object, str]]:
    """(message, attribute) of every primitive of a nested message, depth first in field order."""
    found = []
    for name, kind in msg.get_fields_and_field_types().items():  # type: ignore[attr-defined]
        if "/" in kind:
            found += leaves(getattr(msg, name))
        else:
            found.append((msg, name))
    return found


def to_float(bits: int) -> float:
    return float(np.array([bits], np.uint64).view(np.float64)[0])


@st.composite
def saip_states(draw: st.DrawFn) -> tuple[StampedEncoder, int, int, dict, SaipState]:
    """An encoder for random names and frame_id, a stamp, random values of every field (any
    bits), and the rclpy message holding them."""
    n = draw(st.integers(0, 10))
    name, frame_id = draw(st.lists(text, min_size=n, max_size=n)), draw(text)
    s, ns = draw(sec), draw(nanosec)
    msg = SaipState(name=name)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = s, ns
    values: dict = {}
    for field, kind in list(SaipState.get_fields_and_field_types().items())[2:]:
        if kind == "sequence<double>":
            bits = draw(st.lists(double_bits, min_size=n, max_size=n))
            values[field] = np.array(bits, np.uint64).view(np.float64).tolist()
            setattr(msg, field, array("d", np.array(bits, np.uint64).tobytes()))
        elif kind == "sequence<boolean>":
            values[field] = draw(st.lists(st.booleans(), min_size=n, max_size=n))
            setattr(msg, field, values[field])
        else:
            values[field] = draw_fixed(draw, msg, field, kind)
    return StampedEncoder(SaipState, name, frame_id), s, ns, values, msg


def draw_fixed(draw: st.DrawFn, msg: object, field: str, kind: str) -> object:
    """Any value of a fixed-size field (a uint32, a double of any bits, a nested message of
    doubles, flat), set in ``msg``; the value as the encoder takes it."""
    if kind == "uint32":
        value = draw(st.integers(0, 2**32 - 1))
    elif kind == "double":
        value = to_float(draw(double_bits))
    else:
        parts = leaves(getattr(msg, field))
        flat = [to_float(draw(double_bits)) for _ in parts]
        for (owner, attribute), part in zip(parts, flat, strict=True):
            setattr(owner, attribute, part)
        return flat
    setattr(msg, field, value)
    return value


def assert_rclpys_bytes(case: tuple) -> None:
    """Exactly the reference (padding zero, no slack), which is rclpy's outside the padding; and
    rclpy reads back every field, bit for bit."""
    encoder, s, ns, values, msg = case
    ref, pads = reference_message(msg)
    theirs = serialize_message(msg)
    assert len(theirs) >= len(ref) and outside(theirs, pads, len(ref)) == ref
    mine = encoder.encode(s, ns, values)
    assert mine == ref
    assert reference_message(deserialize_message(mine, type(msg)))[0] == ref


@SETTINGS
@given(saip_states())
def test_saip_state_encoder_writes_rclpys_bytes(case: tuple) -> None:
    assert_rclpys_bytes(case)


OBSERVED = (PoseStamped, WrenchStamped, ContactStatus)  # the simulator's observers' topics


@st.composite
def observed_messages(draw: st.DrawFn) -> tuple[StampedEncoder, int, int, dict, object]:
    """A message of the simulator's observers (no joint names) with any frame_id, stamp and
    bits of every double, its encoder and the values by field."""
    msg_class = draw(st.sampled_from(OBSERVED))
    frame_id, s, ns = draw(text), draw(sec), draw(nanosec)
    msg = msg_class()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = s, ns
    values = {field: draw_fixed(draw, msg, field, kind)
              for field, kind in list(msg_class.get_fields_and_field_types().items())[1:]}
    return StampedEncoder(msg_class, frame_id=frame_id), s, ns, values, msg


@SETTINGS
@given(observed_messages())
def test_stamped_encoder_writes_rclpys_bytes_for_the_observers_topics(case: tuple) -> None:
    assert_rclpys_bytes(case)


def test_a_message_with_joint_names_needs_them_and_one_without_refuses_them() -> None:
    with pytest.raises(TypeError, match="give the names"):
        StampedEncoder(SaipState)
    with pytest.raises(TypeError, match="does not start with"):
        StampedEncoder(PoseStamped, LWR)
    with pytest.raises(TypeError, match="b: sequence<double> has no fixed size"):
        StampedEncoder(message_class({"header": "std_msgs/Header", "b": "sequence<double>"}))


def test_saip_state_layout_is_the_message_classs() -> None:
    """Every field after header and name, in the .msg's order (nested ones whole): a field
    added to SaipState.msg is one more that encode() asks for."""
    encoder = StampedEncoder(SaipState, LWR, "world")
    assert encoder.fields == tuple(SaipState.get_fields_and_field_types())[2:]
    assert encoder.fields[-1] == "compute_time" and "spring_wrench" in encoder.fields


def message_class(fields: dict[str, str]) -> type:
    """A stand-in for a generated class: all the encoder reads of one."""
    return type("Fake", (), {"get_fields_and_field_types": staticmethod(lambda: dict(fields))})


PREFIX = {"header": "std_msgs/Header", "name": "sequence<string>"}


def test_saip_state_encoder_follows_fields_added_or_reordered() -> None:
    """The layout is the class's: a field moved moves in the bytes, a field added must be given."""
    two = StampedEncoder(message_class({**PREFIX, "a": "double", "b": "sequence<boolean>"}),
                           ("j",))
    swapped = StampedEncoder(message_class({**PREFIX, "b": "sequence<boolean>", "a": "double"}),
                               ("j",))
    values = {"a": 1.5, "b": [True]}
    # The names end at byte 32 (28 past the origin): a double there needs 4 bytes of padding.
    prefix = two.encode(0, 0, values)[:32]
    assert two.encode(0, 0, values) == prefix + struct.pack("<4xdI?", 1.5, 1, True)
    assert swapped.encode(0, 0, values) == prefix + struct.pack("<I?7xd", 1, True, 1.5)
    added = StampedEncoder(message_class({**PREFIX, "a": "double", "b": "sequence<boolean>",
                                            "c": "int32"}), ("j",))
    with pytest.raises(ValueError, match=r"\['c'\] missing or unknown"):
        added.encode(0, 0, values)


@pytest.mark.parametrize(("fields", "reason"), [
    ({"header": "std_msgs/Header", "a": "double"}, "does not start with"),
    ({**PREFIX, "label": "string"}, "label: string has no fixed size"),
    ({**PREFIX, "poses": "sequence<geometry_msgs/Pose>"}, "poses: sequence<geometry_msgs/Pose>"),
    ({**PREFIX, "bounded": "sequence<double, 3>"}, "bounded: sequence<double, 3>"),
    ({**PREFIX, "fixed": "double[3]"}, r"fixed: double\[3\]"),
    ({**PREFIX, "inner": "std_msgs/Header"}, "inner.frame_id: string has no fixed size"),
])
def test_saip_state_encoder_refuses_what_has_no_fixed_layout(fields: dict[str, str],
                                                             reason: str) -> None:
    with pytest.raises(TypeError, match=reason):
        StampedEncoder(message_class(fields), LWR)


def test_the_generic_layout_is_the_joint_state_encoders() -> None:
    """A JointState is a header, names and fixed-size fields: the two encoders agree."""
    q = np.linspace(-1.0, 1.0, 7)
    generic = StampedEncoder(JointState, LWR, "world").encode(
        3, 4, {"position": q.tolist(), "velocity": (2 * q).tolist(), "effort": (3 * q).tolist()})
    assert generic == JointStateEncoder(LWR, "world").encode(3, 4, q, 2 * q, 3 * q)


def test_saip_state_encoder_refuses_values_it_cannot_write() -> None:
    encoder = StampedEncoder(message_class({**PREFIX, "a": "double", "b": "sequence<double>",
                                              "p": "geometry_msgs/Point"}), ("j", "k"))
    good = {"a": 1.0, "b": [1.0, 2.0], "p": (0.0, 0.0, 0.0)}
    for bad, reason in (({**good, "b": [1.0]}, "b: 1 values, not 2"),
                        ({**good, "p": (0.0, 0.0)}, "p: 2 values, not 3"),
                        ({**good, "a": "1"}, "does not fit its field"),
                        ({**good, "z": 0.0}, r"\['z'\] missing or unknown")):
        with pytest.raises(ValueError, match=reason):
            encoder.encode(0, 0, bad)
    with pytest.raises(ValueError, match="does not fit"):
        encoder.encode(2**31, 0, good)
    # and what fits is written: after the names (byte 44), a; b's count, padding, b; p
    written = encoder.encode(1, 2, good)
    assert len(written) == 100
    assert written[44:] == struct.pack("<dI4x2d3d", 1.0, 2, 1.0, 2.0, 0.0, 0.0, 0.0)


# --- the decoder: rclpy's fields --------------------------------------------------------------

@SETTINGS
@given(any_joint_state())
def test_joint_state_decoder_reads_rclpys_bytes(parts: tuple) -> None:
    msg = joint_state(*parts)
    theirs = serialize_message(msg)  # slack after the data, garbage in the padding
    assert_view_is(decode_joint_state(theirs), msg)
    assert_view_is(JointStateDecoder(msg.name).decode(theirs), msg)
    assert_view_is(JointStateDecoder(LWR).decode(theirs), msg)


@SETTINGS
@given(uniform_joint_state())
def test_rclpy_reads_the_encoders_bytes(parts: tuple) -> None:
    frame_id, name, p, v, e, s, ns = parts
    msg = deserialize_message(JointStateEncoder(name, frame_id).encode(s, ns, p, v, e), JointState)
    assert fields(msg) == fields(joint_state(*parts))
    command = deserialize_message(TorqueCommandEncoder(name, frame_id).encode(s, ns, e),
                                  TorqueCommand)
    assert fields(command) == fields(torque_command(frame_id, name, e, s, ns))


@SETTINGS
@given(any_joint_state())
def test_torque_command_decoder_reads_rclpys_bytes(parts: tuple) -> None:
    frame_id, name, _, _, effort, s, ns = parts
    msg = torque_command(frame_id, name, effort, s, ns)
    theirs = serialize_message(msg)
    assert_command_is(decode_torque_command(theirs), msg)
    assert_command_is(TorqueCommandDecoder(name).decode(theirs), msg)


def test_decoded_arrays_are_read_only_views() -> None:
    buf = JointStateEncoder(LWR).encode(0, 0, np.arange(7.0), np.zeros(7), np.zeros(7))
    view = JointStateDecoder(LWR).decode(buf)
    assert not view.position.flags.writeable and view.position.base is not None
    assert view.position.dtype == np.float64 and list(view.position) == list(range(7))


# --- the fast path ------------------------------------------------------------------------------

def refuse(monkeypatch: pytest.MonkeyPatch, *functions: str) -> None:
    """Make these functions of the codec fail the test if called."""
    def fail(*_: object) -> None:
        raise AssertionError("a slower path ran")

    for function in functions:
        monkeypatch.setattr(cdr, function, fail)


def garbled(buf: bytes, pads: set[int]) -> bytes:
    """buf with 0xA5 in every padding byte, as Fast CDR may leave them."""
    return bytes(0xA5 if i in pads else b for i, b in enumerate(buf))


@pytest.mark.parametrize("frame_id", ["", "w", "wo", "wor", "world", "base_link"])
@pytest.mark.parametrize("name", [LWR, ("a", "bc", "déf", "ghij", "k"), ()])
def test_fast_path_serves_the_expected_names_whatever_the_padding(
        frame_id: str, name: tuple[str, ...], monkeypatch: pytest.MonkeyPatch) -> None:
    """Both alignments of the arrays (frame_id's length), padding zero or not; the counts'
    shortcut when every array has one value per joint, a loop over them otherwise."""
    q = np.linspace(-1.0, 1.0, len(name))
    uniform, pads = reference(frame_id, name, (q, 2 * q, 3 * q), 7, 8)
    ragged, ragged_pads = reference(frame_id, name, (q[:1], np.zeros(0), q), 7, 8)
    command, command_pads = reference(frame_id, name, (q,), 7, 8)
    refuse(monkeypatch, "_decode", "_read_arrays")
    for buf in (uniform, garbled(uniform, pads)):
        assert_view_is(JointStateDecoder(name).decode(buf),
                       joint_state(frame_id, name, q, 2 * q, 3 * q, 7, 8))
    assert_command_is(TorqueCommandDecoder(name).decode(garbled(command, command_pads)),
                      torque_command(frame_id, name, q, 7, 8))
    monkeypatch.undo()
    refuse(monkeypatch, "_decode")
    assert_view_is(JointStateDecoder(name).decode(garbled(ragged, ragged_pads)),
                   joint_state(frame_id, name, q[:1], np.zeros(0), q, 7, 8))


def test_fast_path_leaves_other_names_to_the_general_path() -> None:
    q = np.zeros(7)
    for other in (LWR[::-1], LWR[:6], (*LWR[:6], "lwr_arm_6_joinT"), (*LWR, "extra")):
        msg = joint_state("", other, q[:len(other)], q[:len(other)], q[:len(other)], 1, 2)
        assert JointStateDecoder(LWR).decode(serialize_message(msg)).name == other


def assert_same_view(a: tuple, b: tuple) -> None:
    """Two views equal field by field, the arrays as bits."""
    assert type(a) is type(b)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            assert same_bits(x, y)
        else:
            assert x == y


@SETTINGS
@given(any_joint_state(), st.data())
def test_fast_and_general_paths_agree(parts: tuple, data: st.DataObject) -> None:
    """On valid messages named as expected or not, and on the same bytes corrupted."""
    msg = joint_state(*parts)
    buf = bytearray(serialize_message(msg))
    expected = data.draw(st.sampled_from([tuple(msg.name), LWR, ()]))
    for _ in range(data.draw(st.integers(0, 3))):
        buf[data.draw(st.integers(0, len(buf) - 1))] ^= data.draw(st.integers(1, 255))
    fast = decode_outcome(JointStateDecoder(expected).decode, bytes(buf))
    general = decode_outcome(decode_joint_state, bytes(buf))
    if isinstance(general, CdrError):
        assert isinstance(fast, CdrError) and str(fast) == str(general)
    else:
        assert_same_view(fast, general)


def decode_outcome(decode: Decode, buf: bytes) -> tuple | CdrError:
    """The view, or the CdrError; any other exception fails the test."""
    try:
        return decode(buf)
    except CdrError as exc:
        return exc


# --- bad bytes ----------------------------------------------------------------------------------

VALID = JointStateEncoder(("a", "bc", "déf"), "world").encode(
    3, 4, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0])
NO_FRAME_ID = JointStateEncoder(("a", "bc", "déf")).encode(
    3, 4, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0])


@pytest.mark.parametrize("decode", [decode_joint_state,
                                    JointStateDecoder(("a", "bc", "déf")).decode,
                                    JointStateDecoder(LWR).decode])
def test_every_truncation_is_refused(decode: Decode) -> None:
    for cut in range(len(VALID)):
        with pytest.raises(CdrError):
            decode(VALID[:cut])
    assert decode(VALID).name == ("a", "bc", "déf")


def test_every_truncation_of_a_torque_command_is_refused() -> None:
    valid = TorqueCommandEncoder(LWR, "").encode(1, 2, np.ones(7))
    for cut in range(len(valid)):
        for decode in (decode_torque_command, TorqueCommandDecoder(LWR).decode):
            with pytest.raises(CdrError):
                decode(valid[:cut])


@SETTINGS
@given(st.data())
def test_corrupted_bytes_are_refused_or_read_as_what_they_say(data: st.DataObject) -> None:
    """Random flips and random uint32 words (absurd counts and lengths): CdrError, or a view
    whose every field the bytes hold (the reference re-encodes it to the same bytes)."""
    buf = bytearray(VALID + bytes(data.draw(st.integers(0, 16))))
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(buf) - 1))
        if data.draw(st.booleans()):
            buf[at] ^= data.draw(st.integers(1, 255))
        else:
            word = data.draw(st.integers(0, 2**32 - 1)).to_bytes(4, "little")
            buf[at:at + 4] = word[:len(buf) - at]
    for decode in (decode_joint_state, JointStateDecoder(("a", "bc", "déf")).decode):
        view = decode_outcome(decode, bytes(buf))
        if isinstance(view, CdrError):
            continue
        ref, pads = reference(view.frame_id, view.name, (view.position, view.velocity,
                                                         view.effort), view.sec, view.nanosec)
        options = {2, 3}  # of the encapsulation, not read
        assert len(ref) <= len(buf) and outside(bytes(buf), pads | options, len(ref)) == \
            outside(ref, options, len(ref))


def test_a_corrupted_double_is_read_as_what_the_bytes_say() -> None:
    """The reading branch of the property above, for certain: a flipped bit of a payload
    double is data, not an error (the last 8 bytes of VALID are effort[2], 9.0)."""
    buf = bytearray(VALID)
    buf[-3] ^= 0x10
    expected = struct.unpack_from("<d", buf, len(buf) - 8)[0]
    assert expected != 9.0
    for decode in (decode_joint_state, JointStateDecoder(("a", "bc", "déf")).decode):
        view = decode(bytes(buf))
        assert list(view.effort) == [7.0, 8.0, expected]
        assert list(view.position) == [1.0, 2.0, 3.0]


def patched(offset: int, fmt: str, *values: object) -> bytes:
    """VALID with values packed at offset."""
    buf = bytearray(VALID)
    struct.pack_into(fmt, buf, offset, *values)
    return bytes(buf)


# Offsets in VALID: frame_id length 12, "world" 16, names count 24, "a" 28..34, "bc" 36..43,
# "déf" 44..53, position count 56, its first double 60 (no padding: 60 is 8 past the origin).
@pytest.mark.parametrize(("buf", "reason"), [
    (b"", "too short: 0 bytes"),
    (VALID[:15], "too short: 15 bytes"),
    (b"\x00\x00" + VALID[2:], "big-endian"),
    (b"\x00\x03" + VALID[2:], "encapsulation 00 03 is not CDR little-endian"),
    (b"\x00\x07" + VALID[2:], "encapsulation 00 07"),
    (patched(12, "<I", 0), "frame_id: length 0"),
    (patched(12, "<I", 2**32 - 1), "frame_id: length 4294967295 at byte 12 runs past the end"),
    (patched(21, "<c", b"x"), "frame_id: no NUL"),
    (patched(17, "<B", 0xC3), r"frame_id: not UTF-8 \(invalid continuation byte at byte 17\)"),
    # The expected names right after a frame_id of length 0 (instead of 1 and its NUL).
    (NO_FRAME_ID[:12] + bytes(4) + NO_FRAME_ID[20:], "frame_id: length 0"),
    (patched(24, "<I", 2**32 - 1), "name: 4294967295 strings cannot fit"),
    # 5 names: name[3] is 00 00 (the position count and the first double's low bytes),
    # name[4]'s length the first double's high word.
    (patched(24, "<I", 5), r"name\[4\]: length 1072693248 at byte 64 runs past the end"),
    (patched(36, "<I", 1000), r"name\[1\]: length 1000 at byte 36"),
    (patched(42, "<c", b"!"), r"name\[1\]: no NUL"),
    (patched(49, "<B", 0xFF), r"name\[2\]: not UTF-8"),
    (patched(56, "<I", 2**31), r"float64\[\] #1: 2147483648 doubles at byte 60 run past the end"),
    (patched(56, "<I", 20), r"float64\[\] #1: 20 doubles"),
    (VALID[:-4], r"float64\[\] #3: 3 doubles at byte 124"),
])
def test_each_malformation_is_named(buf: bytes, reason: str) -> None:
    for decode in (decode_joint_state, JointStateDecoder(("a", "bc", "déf")).decode):
        with pytest.raises(CdrError, match=reason):
            decode(buf)


def test_trailing_bytes_and_options_are_ignored() -> None:
    expected = decode_joint_state(VALID)
    for buf in (VALID + b"\xff" * 64, VALID[:2] + b"\x12\x34" + VALID[4:]):
        assert_same_view(decode_joint_state(buf), expected)
        assert_same_view(JointStateDecoder(("a", "bc", "déf")).decode(buf), expected)


def test_cdr_error_is_a_value_error() -> None:
    assert issubclass(CdrError, ValueError)


# --- through a real subscription ----------------------------------------------------------------

@pytest.fixture(scope="module")
def node() -> Iterator[Node]:
    with GraphProbe() as graph:
        assert graph.node is not None
        yield graph.node


def take(node: Node, sub: object, msg_type: type, raw: bool) -> object:
    """The next message on sub (wait set + take, as saip_common.hot_loop.HotSubscription)."""
    wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
    wait_set.add_subscription(sub.handle)  # type: ignore[attr-defined]
    wait_set.wait(5_000_000_000)
    taken = sub.handle.take_message(msg_type, raw)  # type: ignore[attr-defined]
    assert taken is not None, "nothing arrived within 5 s"
    return taken[0]


def loop(node: Node, msg_type: type, tag: str) -> tuple[object, object]:
    """A publisher and a subscription on one topic of this process, matched."""
    topic = f"cdr_test_{tag}_{os.getpid()}"
    pub = node.create_publisher(msg_type, topic, 10)
    sub = node.create_subscription(msg_type, topic, lambda _: None, 10)
    for _ in range(500):
        if pub.get_subscription_count():
            break
        time.sleep(0.01)
    assert pub.get_subscription_count() == 1
    return pub, sub


def test_over_dds_the_wire_carries_the_encoders_bytes(node: Node) -> None:
    pub, sub = loop(node, JointState, "state")
    q = np.linspace(0.0, 0.6, 7)
    for frame_id in ("", "world"):
        mine = JointStateEncoder(LWR, frame_id).encode(12, 345, q, -q, 2 * q)
        pub.publish(joint_state(frame_id, LWR, q, -q, 2 * q, 12, 345))  # type: ignore[attr-defined]
        wire = take(node, sub, JointState, raw=True)
        assert isinstance(wire, bytes)
        _, pads = reference(frame_id, LWR, (q, -q, 2 * q), 12, 345)
        assert len(wire) == len(mine) and outside(wire, pads, len(wire)) == mine
        pub.publish(mine)  # type: ignore[attr-defined]
        taken = take(node, sub, JointState, raw=False)
        assert isinstance(taken, JointState)
        assert_view_is(JointStateDecoder(LWR).decode(mine), taken)
        assert list(taken.effort) == (2 * q).tolist()


def test_over_dds_a_raw_torque_command_arrives_whole(node: Node) -> None:
    pub, sub = loop(node, TorqueCommand, "command")
    effort = np.array([0.5 * i for i in range(7)])
    mine = TorqueCommandEncoder(LWR).encode(9, 10, effort)
    pub.publish(mine)  # type: ignore[attr-defined]
    msg = take(node, sub, TorqueCommand, raw=False)
    assert isinstance(msg, TorqueCommand)
    assert_command_is(TorqueCommandDecoder(LWR).decode(mine), msg)
    assert list(msg.effort) == effort.tolist() and tuple(msg.name) == LWR
    pub.publish(msg)  # type: ignore[attr-defined]
    assert_command_is(TorqueCommandDecoder(LWR).decode(take(node, sub, TorqueCommand, True)),
                      msg)
