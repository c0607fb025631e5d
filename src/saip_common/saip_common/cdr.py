"""Hand-written CDR for the per-cycle messages: sensor_msgs/JointState, saip_msgs/TorqueCommand,
and the encoder of saip_msgs/SaipState and of the simulator's observers' topics
(`StampedEncoder`).

Why: the 1 kHz loop is CPU-bound, and rclpy's message path is a large part of it. Taking a
message as a Python object (``take_message(type, False)``) or publishing one converts every
field between Python and C, names included, each cycle. With raw take/publish
(``subscription.handle.take_message(type, True)`` returns the serialized ``bytes``;
``Publisher.publish(bytes)`` sends them as they are) this module does the (de)serializing: the
encoder writes only the stamp and the doubles into a buffer whose constant part (header,
frame_id, joint names, counts) is built once; the decoder compares the joint names as one
masked integer and views the doubles in place. Measured (``python -m tools.bench_cdr``,
7 joints, one process, p50 of two runs on a loaded 2-core machine): a JointState costs
4.4-4.7 µs to publish raw instead of 8.0-11.8 µs, and 5.0-5.3 µs to take raw and decode
instead of 12.0-17.2 µs: ~10 µs less per message; a TorqueCommand 3.9 + 4.2-4.3 µs instead
of 7.0-7.6 + 10.4-11.0 µs: ~9 µs less. A SaipState (one step of the real core, 7 joints) goes
from the step's output to bytes in 11.9 µs (``state_values`` + `StampedEncoder.encode`, 4.0 of
it the encode) instead of 32.6 µs (the message filled + ``serialize_message``), hot caches.

Format: XCDR1 (plain CDR) as rmw_fastrtps writes it: a 4-byte encapsulation header
``00 01 00 00`` (CDR little-endian, options ignored on reading), then the fields with each
primitive aligned to its size counted from the byte after the header; a string is a uint32
length including the NUL, its UTF-8 bytes and the NUL; a sequence is a uint32 count and its
elements (an empty sequence of doubles has no alignment gap). Padding bytes are written as
zero and never read (Fast CDR leaves them uninitialised).

What the decoder accepts, and why:

* trailing bytes after the last field, however many: ``rclpy.serialization.serialize_message``
  returns Fast DDS's size estimate, 8-16 bytes longer than the data, and Fast CDR ignores them;
* little-endian only: big-endian (``00 00``) is refused by name, as every other encapsulation
  (parameter lists, XCDR2). rmw_fastrtps writes the host's order, little-endian on every
  platform ROS 2 Jazzy supports;
* strings as the standard has them: a length of at least 1 whose last byte is the NUL, valid
  UTF-8. (Fast CDR also reads a length 0 or a missing NUL; no writer we talk to sends them.)

Anything else raises `CdrError` naming what is wrong and where; never another exception.
Counting refused messages is the caller's job. The decoded arrays are read-only views into
the bytes (unaligned in memory, fine for numpy); copy them to keep them past the bytes' life.
"""

from __future__ import annotations

import importlib
import struct
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from saip_common.stamps import NS_PER_S

# Encapsulation identifiers (DDS-XTypes 7.6.3.1.2): the first two bytes of every payload.
CDR_LE = b"\x00\x01"
CDR_BE = b"\x00\x00"
HEADER = CDR_LE + b"\x00\x00"  # what the encoder writes: CDR_LE, options 0
ORIGIN = len(HEADER)  # alignment is counted from here

_HEAD = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_F64 = np.dtype("<f8")
# The smallest string (uint32 length 1, the NUL), padded to the 4-byte alignment of the next.
_MIN_STRING_BYTES = 8

FloatArray = npt.NDArray[np.float64]
Values = FloatArray | Sequence[float]  # what an encoder writes: one value per joint


class CdrError(ValueError):
    """Bytes that are not a well-formed message of the expected type; the text says why."""


class JointStateView(NamedTuple):
    """A decoded sensor_msgs/JointState; the arrays are read-only views into its bytes."""

    sec: int
    nanosec: int
    frame_id: str
    name: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray


class TorqueCommandView(NamedTuple):
    """A decoded saip_msgs/TorqueCommand; effort is a read-only view into its bytes."""

    sec: int
    nanosec: int
    frame_id: str
    name: tuple[str, ...]
    effort: FloatArray


def _pad(offset: int, size: int) -> int:
    """Bytes to skip at absolute offset so that a primitive of size bytes is aligned."""
    return -(offset - ORIGIN) % size


def _string(text: str) -> bytes:
    """A CDR string (length with the NUL, UTF-8, NUL), without the padding after it."""
    data = text.encode()
    return _U32.pack(len(data) + 1) + data + b"\x00"


def _names_section(names: Sequence[str]) -> tuple[bytes, int]:
    """string[] at a 4-aligned offset, padded to 4 at its end (a uint32 count always follows);
    and a mask with 0x00 at each padding byte, 0xFF elsewhere, as a little-endian integer."""
    data, mask = bytearray(_U32.pack(len(names))), bytearray(b"\xff" * 4)
    for name in names:
        item = _string(name)
        gap = -len(item) % 4
        data += item + bytes(gap)
        mask += b"\xff" * len(item) + bytes(gap)
    return bytes(data), int.from_bytes(mask, "little")


def _header(frame_id: str) -> bytes:
    """The encapsulation header, a zero stamp and frame_id: a std_msgs/Header's bytes."""
    return HEADER + bytes(8) + _string(frame_id)


def _prefix(frame_id: str, names: Sequence[str]) -> bytes:
    """Header, a zero stamp, frame_id and the names: everything before the first sequence."""
    head = _header(frame_id)
    return head + bytes(_pad(len(head), 4)) + _names_section(names)[0]


def _read_string(buf: bytes, offset: int, what: str) -> tuple[str, int]:
    """The string at a 4-aligned offset and the offset after it (padding not skipped)."""
    if offset + 4 > len(buf):
        raise CdrError(f"{what}: its length runs past the end ({len(buf)} bytes)")
    (length,) = _U32.unpack_from(buf, offset)
    end = offset + 4 + length
    if length == 0:
        raise CdrError(f"{what}: length 0 (a CDR string holds at least its NUL)")
    if end > len(buf):
        raise CdrError(f"{what}: length {length} at byte {offset} runs past the end "
                       f"({len(buf)} bytes)")
    if buf[end - 1] != 0:
        raise CdrError(f"{what}: no NUL at its end (byte {end - 1})")
    try:
        return buf[offset + 4:end - 1].decode(), end
    except UnicodeDecodeError as exc:
        raise CdrError(f"{what}: not UTF-8 ({exc.reason} at byte {offset + 4 + exc.start})"
                       ) from None


def _read_doubles(buf: bytes, offset: int, what: str) -> tuple[FloatArray, int]:
    """The float64[] at a 4-aligned offset (a view) and the offset after it."""
    if offset + 4 > len(buf):
        raise CdrError(f"{what}: its count runs past the end ({len(buf)} bytes)")
    (count,) = _U32.unpack_from(buf, offset)
    offset += 4
    if count:
        offset += _pad(offset, 8)
    if count > (len(buf) - offset) // 8:
        raise CdrError(f"{what}: {count} doubles at byte {offset} run past the end "
                       f"({len(buf)} bytes)")
    return np.frombuffer(buf, _F64, count, offset), offset + 8 * count


def _check_header(buf: bytes) -> None:
    """Refuse what is too short for the stamp and frame_id length, or not CDR_LE."""
    if len(buf) < ORIGIN + _HEAD.size:
        raise CdrError(f"too short: {len(buf)} bytes, the header and stamp take "
                       f"{ORIGIN + _HEAD.size}")
    kind = buf[:2]
    if kind == CDR_BE:
        raise CdrError("big-endian CDR (encapsulation 00 00) is not supported")
    if kind != CDR_LE:
        raise CdrError(f"encapsulation {kind.hex(' ')} is not CDR little-endian (00 01)")


def header_stamp_ns(buf: bytes) -> int:
    """The header stamp [ns] of a serialized message whose first field is a std_msgs/Header,
    without decoding the rest (a runner polling where the simulation is needs no more)."""
    _check_header(buf)
    sec, nanosec = _STAMP.unpack_from(buf, ORIGIN)
    return sec * NS_PER_S + nanosec


def _read_arrays(buf: bytes, offset: int, arrays: int) -> list[FloatArray]:
    """`arrays` float64[] from a 4-aligned offset on."""
    values = []
    for i in range(arrays):
        array, offset = _read_doubles(buf, offset, f"float64[] #{i + 1}")
        values.append(array)
    return values


def _decode(buf: bytes, arrays: int) -> tuple[int, int, str, tuple[str, ...], list[FloatArray]]:
    """stamp, frame_id, string[] name, then `arrays` float64[]: the general path."""
    _check_header(buf)
    sec, nanosec = _STAMP.unpack_from(buf, ORIGIN)
    frame_id, offset = _read_string(buf, ORIGIN + 8, "frame_id")
    offset += _pad(offset, 4)
    if offset + 4 > len(buf):
        raise CdrError(f"name: its count runs past the end ({len(buf)} bytes)")
    (count,) = _U32.unpack_from(buf, offset)
    offset += 4
    if count > (len(buf) - offset) // _MIN_STRING_BYTES:
        raise CdrError(f"name: {count} strings cannot fit in the {len(buf) - offset} bytes left")
    names = []
    for i in range(count):
        name, offset = _read_string(buf, offset, f"name[{i}]")
        names.append(name)
        offset += _pad(offset, 4)
    return sec, nanosec, frame_id, tuple(names), _read_arrays(buf, offset, arrays)


def _arrays_layout(n: int, arrays: int, first_gap: int) -> tuple[struct.Struct, list[int]]:
    """`arrays` float64[] of n values each, the first count followed by first_gap padding
    bytes: a Struct reading the counts (its size that of the whole), the arrays' offsets."""
    fmt, offsets, at = "<", [], 0
    for i in range(arrays):
        fmt, at = fmt + "I", at + 4
        if n:
            gap = first_gap if i == 0 else 4  # an array of doubles ends 8-aligned
            fmt, at = fmt + f"{gap}x{8 * n}x", at + gap
        offsets.append(at)
        at += 8 * n
    return struct.Struct(fmt), offsets


class _Decoder:
    """The general path, with a fast one for messages naming the expected joints in order
    (one masked comparison) with one value per joint in every array (one unpack of counts)."""

    def __init__(self, expected_names: Sequence[str], arrays: int) -> None:
        self.expected_names = tuple(expected_names)
        self._arrays = arrays
        section, mask = _names_section(self.expected_names)
        self._section_len = len(section)
        self._mask = mask
        self._section = int.from_bytes(section, "little")
        n = len(self.expected_names)
        self._counts = (n,) * arrays
        # The arrays start 4-aligned: 0 (a gap after the first count) or 4 past 8-aligned.
        self._layouts = [_arrays_layout(n, arrays, gap) for gap in (4, 0)]

    def _fields(self, buf: bytes) -> tuple[int, int, str, tuple[str, ...], list[FloatArray]]:
        """As `_decode`, skipping the per-name parsing when the names are the expected ones."""
        if len(buf) < ORIGIN + _HEAD.size or buf[:2] != CDR_LE:
            return _decode(buf, self._arrays)
        sec, nanosec, length = _HEAD.unpack_from(buf, ORIGIN)
        end = ORIGIN + _HEAD.size + length  # of frame_id
        start = end + _pad(end, 4)  # of the names
        after = start + self._section_len
        if (length == 0 or after > len(buf) or buf[end - 1] != 0
                or int.from_bytes(buf[start:after], "little") & self._mask != self._section):
            return _decode(buf, self._arrays)
        try:
            frame_id = buf[ORIGIN + _HEAD.size:end - 1].decode()
        except UnicodeDecodeError:
            return _decode(buf, self._arrays)  # which says where
        counts, offsets = self._layouts[(after - ORIGIN) % 8 // 4]
        if after + counts.size <= len(buf) and counts.unpack_from(buf, after) == self._counts:
            n = len(self.expected_names)
            values = [np.frombuffer(buf, _F64, n, after + at) for at in offsets]
        else:
            values = _read_arrays(buf, after, self._arrays)
        return sec, nanosec, frame_id, self.expected_names, values


class JointStateDecoder(_Decoder):
    """Decodes sensor_msgs/JointState bytes; fast when the names are `expected_names`."""

    def __init__(self, expected_names: Sequence[str]) -> None:
        super().__init__(expected_names, 3)

    def decode(self, buf: bytes) -> JointStateView:
        """The message in buf; `CdrError` if it is not a well-formed JointState."""
        sec, nanosec, frame_id, name, (position, velocity, effort) = self._fields(buf)
        return JointStateView(sec=sec, nanosec=nanosec, frame_id=frame_id, name=name,
                              position=position, velocity=velocity, effort=effort)


class TorqueCommandDecoder(_Decoder):
    """Decodes saip_msgs/TorqueCommand bytes; fast when the names are `expected_names`."""

    def __init__(self, expected_names: Sequence[str]) -> None:
        super().__init__(expected_names, 1)

    def decode(self, buf: bytes) -> TorqueCommandView:
        """The message in buf; `CdrError` if it is not a well-formed TorqueCommand."""
        sec, nanosec, frame_id, name, (effort,) = self._fields(buf)
        return TorqueCommandView(sec=sec, nanosec=nanosec, frame_id=frame_id, name=name,
                                 effort=effort)


def decode_joint_state(buf: bytes) -> JointStateView:
    """Any sensor_msgs/JointState (the general path; `CdrError` if malformed)."""
    sec, nanosec, frame_id, name, (position, velocity, effort) = _decode(buf, 3)
    return JointStateView(sec=sec, nanosec=nanosec, frame_id=frame_id, name=name,
                          position=position, velocity=velocity, effort=effort)


def decode_torque_command(buf: bytes) -> TorqueCommandView:
    """Any saip_msgs/TorqueCommand (the general path; `CdrError` if malformed)."""
    sec, nanosec, frame_id, name, (effort,) = _decode(buf, 1)
    return TorqueCommandView(sec=sec, nanosec=nanosec, frame_id=frame_id, name=name,
                             effort=effort)


class _Encoder:
    """A message buffer whose constant part is written once; per call the stamp and doubles."""

    def __init__(self, names: Sequence[str], frame_id: str, arrays: int) -> None:
        self.names = tuple(names)
        n = len(self.names)
        buf = bytearray(_prefix(frame_id, self.names))
        offsets = []
        for _ in range(arrays):
            buf += _U32.pack(n)
            if n:  # an empty array has no alignment gap
                buf += bytes(_pad(len(buf), 8))
            offsets.append(len(buf))
            buf += bytes(8 * n)
        self._buf = buf
        self._views = [np.frombuffer(buf, _F64, n, at) for at in offsets]  # writable: a bytearray

    def _write(self, sec: int, nanosec: int, arrays: Sequence[Values]) -> bytes:
        try:
            _STAMP.pack_into(self._buf, ORIGIN, sec, nanosec)
        except struct.error as exc:
            raise ValueError(f"stamp ({sec}, {nanosec}) is not (int32, uint32): {exc}") from None
        n = len(self.names)
        for view, values in zip(self._views, arrays, strict=True):
            if len(values) != n:  # numpy would broadcast a single value to every joint
                raise ValueError(f"{len(values)} values for {n} joints")
            view[:] = values
        return bytes(self._buf)


class JointStateEncoder(_Encoder):
    """sensor_msgs/JointState bytes for fixed joint names and frame_id, ready for publish().

    ``encode`` returns a copy of the buffer (~0.1 µs): rclpy's ``Publisher.publish`` sends
    ``bytes`` raw and refuses a bytearray or memoryview.
    """

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        super().__init__(names, frame_id, 3)

    def encode(self, sec: int, nanosec: int, position: Values, velocity: Values,
               effort: Values) -> bytes:
        """The message stamped (sec, nanosec) with one value per joint in each array."""
        return self._write(sec, nanosec, (position, velocity, effort))


class TorqueCommandEncoder(_Encoder):
    """saip_msgs/TorqueCommand bytes for fixed joint names and frame_id, ready for publish()."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        super().__init__(names, frame_id, 1)

    def encode(self, sec: int, nanosec: int, effort: Values) -> bytes:
        """The command stamped (sec, nanosec) with one effort per joint."""
        return self._write(sec, nanosec, (effort,))


# Primitive field types (rosidl's names, as get_fields_and_field_types() gives them) and their
# struct codes; CDR aligns each to its own size.
_PRIMITIVES = {"boolean": "?", "octet": "B", "uint8": "B", "int8": "b", "uint16": "H",
               "int16": "h", "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q",
               "float": "f", "double": "d"}
_PREFIX_FIELDS = (("header", "std_msgs/Header"), ("name", "sequence<string>"))

# One field's value for `StampedEncoder.encode`: a primitive, a sequence of one value per joint,
# or a nested message's primitives flat, in their fields' order (a Pose: x, y, z, qx, qy, qz, qw).
Field = float | bool | Sequence[float] | Sequence[bool]


def _nested_primitives(type_name: str, path: str) -> list[str]:
    """The struct codes of a nested message type's primitives, depth first in field order;
    TypeError for anything of variable size (strings, sequences), which a fixed layout cannot
    hold."""
    package, _, name = type_name.partition("/")
    msg_class = getattr(importlib.import_module(f"{package}.msg"), name)
    codes = []
    for field, kind in msg_class.get_fields_and_field_types().items():
        if kind in _PRIMITIVES:
            codes.append(_PRIMITIVES[kind])
        elif "/" in kind and "<" not in kind and "[" not in kind:
            codes += _nested_primitives(kind, f"{path}.{field}")
        else:
            raise TypeError(f"{path}.{field}: {kind} has no fixed size")
    return codes


class _Plan(NamedTuple):
    """How encode() flattens one field: `size` values (None: one primitive), after the count
    of a sequence if `counted`."""

    name: str
    size: int | None
    counted: bool


class StampedEncoder:
    """Message bytes for a fixed frame_id (and fixed joint names), ready for publish(): a
    message of a header, then a string[] name if ``names`` are given, then fields of fixed
    size: saip_msgs/SaipState with the joints' names; geometry_msgs/PoseStamped and
    WrenchStamped, saip_msgs/ContactStatus without.

    The layout is read from the message class (``get_fields_and_field_types()``, nested types
    imported by name), so a field added to the .msg changes it, and `encode` refuses values
    that do not name every field after the prefix: primitives, sequences of one value per
    joint, nested messages of primitives. A fixed prefix and fixed lengths fix every offset
    after it, so the body is one `struct.Struct` (its padding as ``x``) packed per call.
    The class is an argument so that this module imports without ROS.
    """

    def __init__(self, msg_class: type, names: Sequence[str] | None = None,
                 frame_id: str = "") -> None:
        self.names = tuple(names or ())
        n = len(self.names)
        fields = list(msg_class.get_fields_and_field_types().items())
        prefix = _PREFIX_FIELDS if names is not None else _PREFIX_FIELDS[:1]
        if tuple(fields[:len(prefix)]) != prefix or (
                names is None and tuple(fields[1:2]) == _PREFIX_FIELDS[1:]):
            raise TypeError(f"{msg_class.__name__} does not start with {prefix}"
                            + (" alone: give the names" if names is None else ""))
        fields = fields[len(prefix):]
        self._buf = bytearray(_prefix(frame_id, self.names) if names is not None
                              else _header(frame_id))
        at, fmt, plan = len(self._buf), ["<"], []

        def put(code: str, count: int = 1) -> None:
            nonlocal at
            size = struct.calcsize(code)
            gap = _pad(at, size)
            fmt.append(f"{gap}x" * bool(gap) + f"{count}" * (count > 1) + code)
            at += gap + count * size

        for name, kind in fields:
            element = kind.removeprefix("sequence<").removesuffix(">")
            if kind in _PRIMITIVES:
                put(_PRIMITIVES[kind])
                plan.append(_Plan(name=name, size=None, counted=False))
            elif kind.startswith("sequence<") and element in _PRIMITIVES and names is not None:
                put("I")
                if n:  # an empty sequence has no alignment gap
                    put(_PRIMITIVES[element], n)
                plan.append(_Plan(name=name, size=n, counted=True))
            elif "/" in kind and "<" not in kind and "[" not in kind:
                codes = _nested_primitives(kind, name)
                for code in codes:
                    put(code)
                plan.append(_Plan(name=name, size=len(codes), counted=False))
            else:
                raise TypeError(f"{name}: {kind} has no fixed size")
        self.fields = tuple(item.name for item in plan)
        self._keys = frozenset(self.fields)
        self._plan = tuple(plan)
        self._body = struct.Struct("".join(fmt))
        self._body_at = len(self._buf)
        self._buf += bytes(self._body.size)

    def encode(self, sec: int, nanosec: int, fields: Mapping[str, Field]) -> bytes:
        """The message stamped (sec, nanosec) with `fields` by name: every field of `fields`
        (the attribute) exactly; ValueError for another set, a wrong length or a value that
        does not fit its type."""
        if fields.keys() != self._keys:
            raise ValueError(f"fields {sorted(fields.keys() ^ self._keys)} missing or unknown")
        args: list[Field] = []
        for name, size, counted in self._plan:
            value = fields[name]
            if size is None:
                args.append(value)
                continue
            if len(value) != size:  # type: ignore[arg-type]
                raise ValueError(f"{name}: {len(value)} values, not {size}")  # type: ignore[arg-type]
            if counted:
                args.append(size)
            args += value  # type: ignore[arg-type]
        try:
            _STAMP.pack_into(self._buf, ORIGIN, sec, nanosec)
            self._body.pack_into(self._buf, self._body_at, *args)
        except struct.error as exc:
            raise ValueError(f"a value does not fit its field: {exc}") from None
        return bytes(self._buf)
