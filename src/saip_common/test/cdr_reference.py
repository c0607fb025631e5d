"""An independent XCDR1 writer for the codec's tests: walks a message's values field by field.

Why a module of its own: the SaipState encoder is checked against it in saip_common's tests
and in saip_controller's (real core steps), and neither test module should import the other.
"""

from __future__ import annotations

import struct


def outside(buf: bytes, pads: set[int], size: int) -> bytes:
    """buf up to size with its padding bytes zeroed: what a comparison may look at."""
    return bytes(0 if i in pads else b for i, b in enumerate(buf[:size]))


# What `reference_message` writes: rosidl's primitive names and their struct codes.
CODES = {"boolean": "?", "int32": "i", "uint32": "I", "double": "d"}


def reference_message(msg: object) -> tuple[bytes, set[int]]:
    """Any message of the types in CODES, strings, sequences and nested messages, walked field
    by field as XCDR1 states it (padding zero); and the padding's indices. Independent of the
    encoder's compiled layout: this walks values, the encoder packs one Struct."""
    out, pads = bytearray(b"\x00\x01\x00\x00"), set()

    def align(size: int) -> None:
        while (len(out) - 4) % size:
            pads.add(len(out))
            out.append(0)

    def write(value: object, kind: str) -> None:
        if kind == "string":
            align(4)
            data = value.encode()  # type: ignore[attr-defined]
            out.extend(struct.pack("<I", len(data) + 1) + data + b"\x00")
        elif kind.startswith("sequence<"):
            align(4)
            out.extend(struct.pack("<I", len(value)))  # type: ignore[arg-type]
            for item in value:  # type: ignore[attr-defined]
                write(item, kind[len("sequence<"):-1])
        elif kind in CODES:
            align(struct.calcsize(CODES[kind]))
            out.extend(struct.pack("<" + CODES[kind], value))
        else:
            for name, field_kind in value.get_fields_and_field_types().items():  # type: ignore[attr-defined]
                write(getattr(value, name), field_kind)

    write(msg, "message")
    return bytes(out), pads
