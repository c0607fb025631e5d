"""Read the project's bags through the ``mcap`` library; decode with the bag's own definitions.

Why ``mcap`` and not a bag reader: the recorder (`saip_tools.record`) writes through
``rosbags``, and a bag whose recorder was killed keeps its last chunks without a summary, which
a streaming MCAP reader still reads to the end. Messages decode with the definitions the bag
carries in its schema records (``ros2msg``), so a bag stays readable without the workspace
that recorded it.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg


class BagError(RuntimeError):
    """A bag that cannot be read; the message names the path and why."""


@dataclass(frozen=True, kw_only=True)
class BagMessage:
    """One recorded message: ``log_time_ns`` is when the recorder received it [ns]."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes  # CDR, as published


def mcap_file(bag: Path) -> Path:
    """The MCAP file of a bag directory (or ``bag`` itself if it is the file)."""
    if bag.is_file():
        return bag
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{bag}: expected one .mcap file, found {[f.name for f in files]}")
    return files[0]


class Bag:
    """The messages of one bag in receive order, and their decoding."""

    def __init__(self, bag: Path) -> None:
        self.path = mcap_file(bag)
        self._typestore = get_typestore(Stores.EMPTY)
        self._registered: set[str] = set()

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all if None) by receive time; a file cut off by a killed
        recorder ends at its last whole record."""
        wanted = None if topics is None else list(topics)
        with self.path.open("rb") as stream:
            try:
                for schema, channel, message in make_reader(stream).iter_messages(
                        topics=wanted, log_time_order=True):
                    if schema is None or schema.encoding != "ros2msg":
                        raise BagError(f"{self.path}: {channel.topic} has no ros2msg schema")
                    if schema.name not in self._registered:
                        self._typestore.register(get_types_from_msg(schema.data.decode(),
                                                                    schema.name))
                        self._registered.add(schema.name)
                    yield BagMessage(topic=channel.topic, msgtype=schema.name,
                                     log_time_ns=message.log_time, data=message.data)
            except EndOfFile:
                return

    def decode(self, message: BagMessage) -> Any:
        """The message as a ``rosbags`` message object (fields as in the definition)."""
        return self._typestore.deserialize_cdr(message.data, message.msgtype)

