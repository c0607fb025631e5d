"""Record ROS 2 topics into a rosbag2 bag where rosbag2 does not exist (embedded environment).

Why: the PyPI wheels of ROS 2 Jazzy have rclpy but no rosbag2. This recorder takes the raw
CDR bytes of rclpy subscriptions (``raw=True``) and writes them unchanged, stamped with their
receive time, in receive order across topics, through the ``rosbags`` writer: bag format
version 8 (Jazzy's), MCAP storage by default (Jazzy's default) or sqlite3, the distribution
named ``jazzy`` in the metadata. A system ``ros2 bag info`` / ``ros2 bag play`` and Foxglove
read it.

The receive time is the reception time rmw reports for each message (system clock), as
rosbag2 records by default. With ``--use-sim-time`` (rosbag2's option) it is on the run's
clock instead: the simulated time ``/clock`` read at that reception, i.e. the value of the last
``/clock`` message received before the message (0 before the first). rosbag2 reads its clock
when its callback runs; reading it at rmw's reception makes the stamp independent of when the
burst is taken. The bag's timeline is then the arm's: ``ros2 bag play --clock`` replays
simulated time.

Cost: one thread and no executor per message. It waits on one wait set holding every recorded
subscription and takes each queue empty, at most one such burst every ``BURST_PERIOD_S``
(10 ms), so it wakes ~100 times a second whatever the message rate: ~8 % of one core for the
loop's three topics at 1 kHz (3000 messages/s), against ~40 % with rclpy's executor calling
back per message (``python -m tools.bench_recorder``; docs/performance.md). Graph polling,
the node's own services (parameters, type description) and its subscriptions' QoS events run
in the same thread every polling interval, the flush every flush interval.

Usage::

    ros2 run saip_tools record -o OUT_DIR [-s mcap|sqlite3] [--use-sim-time] (TOPIC... | -a)

rosbag2 behaviour reproduced (read from rosbag2, not copied):

- Late discovery: the graph is polled every ``--polling-interval`` ms (rosbag2: 100 ms); a
  wanted topic is subscribed once it has a publisher, since only then are its type and QoS known.
- QoS adaptation: reliable only if every publisher offers reliable, transient-local only if
  every publisher does; depth 1000, so that a 1 kHz stream survives a 1 s stall. A
  publisher appearing later whose offer the subscription cannot match is reported, not
  resubscribed (rosbag2 does the same).
- The publishers' offered QoS profiles are stored per topic (MCAP channel metadata
  ``offered_qos_profiles`` and metadata.yaml, integer-coded as version 8 wants): ``ros2 bag play``
  rebuilds its publishers' QoS from them.
- Message definitions are embedded (MCAP schema encoding ``ros2msg``, message encoding ``cdr``,
  profile ``ros2``): standard types from rosbags' Jazzy typestore, any other type from
  ``<prefix>/share/<pkg>/msg/<Name>.msg`` on AMENT_PREFIX_PATH, nested types resolved recursively.
  The RIHS01 hash is compared with the one the publisher advertises; a mismatch is reported.
- ``--all`` skips hidden topics (a name part starting with ``_``), as rosbag2 does.

Stopping: SIGINT and SIGTERM (seen within 0.1 s) first write what was received or published
before the stop and is still queued or in flight, until no such message arrived for 0.3 s (at
most 5 s); messages both published and received after the stop (their source and reception
timestamps, on the system clock) are counted in the log, not written, so a topic that keeps
going does not hold the stop for 5 s nor extend the bag past it (either timestamp keeps a
message: a publisher on another host whose clock runs ahead loses none received in time).
Then the writer is closed (MCAP summary and footer, metadata.yaml) and the messages recorded
per topic are printed (metadata.yaml holds the same counts, so there is no separate JSON
sidecar).

SIGKILL: nothing is finalised, there is no metadata.yaml. With MCAP the file keeps its header
and every chunk written so far, each followed by its message indexes (a topic's schema and
channel records are in the chunk that was open when it was subscribed); the summary and footer
are missing. A streaming MCAP reader (or ``mcap recover``) reads those chunks; rosbags' Reader
and ``ros2 bag info`` do not open the bag as it is. rosbags closes a chunk at 1 MiB; this
recorder also closes the open chunk and flushes the file every ``--flush-interval`` seconds
(default 1 s), so a SIGKILL loses at most the last interval (or 1 MiB), plus what was still
queued in DDS or held for the next burst. With sqlite3 the transaction is committed at each
flush: the database keeps every row up to the last flush. The flush uses rosbags 0.11 storage
internals (``McapWriter.close_chunk``, ``Sqlite3Writer.conn``); the SIGKILL test catches a
change of them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import threading
import time
from bisect import bisect_right
from dataclasses import dataclass
from datetime import datetime
from operator import itemgetter
from pathlib import Path
from typing import TYPE_CHECKING

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock

from saip_common.stamps import NS_PER_S, stamp_ns

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rclpy.topic_endpoint_info import TopicEndpointInfo
    from rosbags.interfaces import Connection
    from rosbags.interfaces.typing import Fielddefs, Typesdict
    from rosbags.typesys.store import Typestore

BAG_VERSION = 8
"""rosbag2 metadata version written by Jazzy (9 is Kilted's)."""
SUBSCRIPTION_DEPTH = 1000
# One wake-up takes every message queued since the last: at most one burst per period, so the
# cost per message does not include a wake-up (3 topics at 1 kHz: ~30 messages a burst).
BURST_PERIOD_S = 0.01
# A signal handler runs only once the wait returns: when idle, wait at most this long.
STOP_POLL_S = 0.1
# On stop, keep writing until nothing published before it arrived for this long (what was
# in flight), at most:
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 5.0
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
ROS_DISTRO = 'jazzy'
"""The distribution the bag names (rosbags writes its own name): this workspace's, whether the
wheels of requirements.in or a system ROS (setup_env.py requires ROS_DISTRO=jazzy there)."""
DISTRO_LINE = re.compile(r'^(\s*ros_distro: )rosbags$', re.MULTILINE)
CLOCK_TOPIC = '/clock'
# Every /clock sample counts (a lost one only coarsens the stamps); best effort matches any.
CLOCK_QOS = QoSProfile(depth=SUBSCRIPTION_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)


def node_name(pid: int) -> str:
    """The recorder's node name: its process id in it, so that a test or a runner can wait
    for one given recorder in the graph."""
    return f'saip_record_{pid}'


class RecorderError(Exception):
    """The recorder cannot do what was asked."""


class TypeResolutionError(RecorderError):
    """A message type has no usable definition or Python class."""


# --- message types -------------------------------------------------------------------------


def ament_prefixes() -> list[Path]:
    """Prefixes of AMENT_PREFIX_PATH, in search order."""
    return [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def split_type(msgtype: str) -> tuple[str, str, str]:
    """'pkg/msg/Name' -> ('pkg', 'msg', 'Name')."""
    parts = msgtype.split('/')
    if len(parts) != 3 or not all(parts):
        msg = f'message type {msgtype!r} is not of the form pkg/msg/Name'
        raise TypeResolutionError(msg)
    return parts[0], parts[1], parts[2]


def find_msg_file(msgtype: str, prefixes: Sequence[Path]) -> Path:
    """The first ``<prefix>/share/<pkg>/<kind>/<Name>.msg`` for msgtype."""
    pkg, kind, name = split_type(msgtype)
    for prefix in prefixes:
        path = prefix / 'share' / pkg / kind / f'{name}.msg'
        if path.is_file():
            return path
    msg = f'no {pkg}/{kind}/{name}.msg for {msgtype!r} under prefixes {[str(p) for p in prefixes]}'
    raise TypeResolutionError(msg)


def nested_type_names(fields: Fielddefs) -> list[str]:
    """Names of the message types used by fields (scalars, arrays and sequences)."""
    names = []
    for _, desc in fields:
        node, arg = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
        if node == Nodetype.NAME:
            names.append(arg)
    return names


def ensure_registered(typestore: Typestore, msgtype: str, prefixes: Sequence[Path]) -> None:
    """Register msgtype and every nested type the typestore lacks, from their .msg files."""
    found: Typesdict = {}
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs or name in found:
            continue
        found.update(get_types_from_msg(find_msg_file(name, prefixes).read_text(), name))
        pending.extend(nested_type_names(found[name][1]))
    if found:
        typestore.register(found)


def import_message_class(msgtype: str) -> type:
    """The generated Python class of msgtype, which rclpy needs to subscribe (even raw)."""
    pkg, kind, name = split_type(msgtype)
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError) as err:
        msg = f'no Python class for {msgtype!r} ({err}); is its package built and sourced?'
        raise TypeResolutionError(msg) from err


# --- QoS -----------------------------------------------------------------------------------


def adapted_qos(offers: Sequence[QoSProfile]) -> QoSProfile:
    """The request that matches every offer (rosbag2's adapt_request_to_offers)."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def qos_time(duration: Duration) -> QosTime:
    """rclpy Duration -> (sec, nsec); infinite stays RMW_DURATION_INFINITE."""
    sec, nsec = divmod(duration.nanoseconds, NS_PER_S)
    return QosTime(sec, nsec)


def bag_qos(offer: QoSProfile) -> Qos:
    """An offered profile as rosbags stores it (rmw's integer codes)."""
    return Qos(
        QosHistory(int(offer.history)),
        offer.depth,
        QosReliability(int(offer.reliability)),
        QosDurability(int(offer.durability)),
        qos_time(offer.deadline),
        qos_time(offer.lifespan),
        QosLiveliness(int(offer.liveliness)),
        qos_time(offer.liveliness_lease_duration),
        offer.avoid_ros_namespace_conventions,
    )


def matches(request: QoSProfile, offers: Sequence[QoSProfile]) -> bool:
    """Whether request still matches every offer (reliability and durability)."""
    adapted = adapted_qos(offers)
    reliability_ok = (
        request.reliability == ReliabilityPolicy.BEST_EFFORT
        or adapted.reliability == ReliabilityPolicy.RELIABLE
    )
    durability_ok = (
        request.durability == DurabilityPolicy.VOLATILE
        or adapted.durability == DurabilityPolicy.TRANSIENT_LOCAL
    )
    return reliability_ok and durability_ok


# --- storage -------------------------------------------------------------------------------


def flush_storage(writer: Writer) -> None:
    """Make everything written so far survive a SIGKILL (see the module docstring)."""
    storage = writer.storage
    if isinstance(storage, McapWriter):
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()
    elif isinstance(storage, Sqlite3Writer):
        storage.conn.commit()


def named_distro(metadata: str) -> str:
    """rosbags' metadata text with ROS_DISTRO in place of its own name."""
    text, count = DISTRO_LINE.subn(rf'\g<1>{ROS_DISTRO}', metadata, count=1)
    if count != 1:
        msg = 'rosbags wrote no `ros_distro: rosbags` line; its metadata layout changed'
        raise RuntimeError(msg)
    return text


def close_writer(writer: Writer) -> None:
    """Close the bag naming ROS_DISTRO where rosbag2 reads it: metadata.yaml and the copy in
    the storage (MCAP metadata record, sqlite3 metadata table)."""
    storage = writer.storage
    if storage is None:
        return
    close_storage = storage.close
    storage.close = lambda version, metadata: close_storage(version, named_distro(metadata))
    writer.close()
    writer.metapath.write_text(named_distro(writer.metapath.read_text()))


def message_counts(writer: Writer) -> dict[str, int]:
    """Messages written per topic."""
    return {conn.topic: writer.counts[conn.id] for conn in writer.connections}


# --- node ----------------------------------------------------------------------------------


def now_ns() -> int:
    """The clock of rmw's reception timestamps: the system clock (the record timestamps
    without --use-sim-time, as rosbag2's)."""
    return time.time_ns()


def receive_stamp(info: dict[str, int | None]) -> int:
    """A message's record timestamp: when it was received, on now_ns's clock [ns].

    rmw's reception time (rosbag2 records the same), so that the stamp does not depend on when
    the burst was taken; an rmw that does not report it gives 0, and then it is the take's time.
    """
    return info['received_timestamp'] or now_ns()


class EventsOnly(CallbackGroup):
    """The recorded subscriptions' group: the executor serves their QoS events (rclpy's
    incompatible-QoS warning) but never takes their messages; the record loop does."""

    def can_execute(self, entity: object) -> bool:
        """Everything but the subscription itself."""
        return not isinstance(entity, Subscription)

    def beginning_execution(self, entity: object) -> bool:
        """As can_execute (no exclusion: one thread)."""
        return self.can_execute(entity)

    def ending_execution(self, entity: object) -> None:
        """Nothing to release."""


def _taken_by_the_record_loop(_data: bytes) -> None:
    """The callback rclpy requires; never called (see EventsOnly)."""


@dataclass(frozen=True)
class RecordOptions:
    """What to record, where, and how often to poll and flush."""

    output: Path
    topics: frozenset[str]
    record_all: bool
    storage: StoragePlugin
    polling_interval_s: float
    flush_interval_s: float
    use_sim_time: bool = False


@dataclass
class Subscribed:
    """A recorded topic: its subscription, bag connection, the QoS requested and the
    publishers seen."""

    subscription: Subscription
    connection: Connection
    request: QoSProfile
    publisher_count: int


STAMP = itemgetter(0)
"""Key of a pending (stamp, connection, data) message."""


class SimClock:
    """The run's clock as the recorder received it: each /clock sample with its reception
    time, to read the simulated time at any later reception."""

    def __init__(self) -> None:
        self._received_ns: list[int] = []
        self._sim_ns: list[int] = []

    def add(self, received_ns: int, data: bytes) -> None:
        """One serialized rosgraph_msgs/Clock received at received_ns (system clock)."""
        clock = deserialize_message(data, Clock).clock
        self._received_ns.append(received_ns)
        self._sim_ns.append(stamp_ns(clock))

    def at(self, received_ns: int) -> int:
        """Simulated time of the last sample received up to received_ns; 0 before any (as a
        ROS clock with use_sim_time reads before its first /clock)."""
        index = bisect_right(self._received_ns, received_ns) - 1
        return self._sim_ns[index] if index >= 0 else 0

    def forget_before(self, received_ns: int) -> None:
        """Drop the samples no message received after received_ns can need."""
        keep = max(0, bisect_right(self._received_ns, received_ns) - 1)
        del self._received_ns[:keep], self._sim_ns[:keep]


class Recorder(Node):
    """Subscribes to wanted topics as they appear and writes their raw messages to a bag.

    Why not an executor per message: rclpy's executor spends ~100 µs of Python on each
    callback (it rebuilds its wait set). `record_until` takes the messages in bursts instead
    (module docstring); an executor spun without waiting, once per polling interval, serves the
    rest of the node. Everything runs in one thread: the writer is never shared.
    """

    def __init__(self, writer: Writer, options: RecordOptions) -> None:
        super().__init__(node_name(os.getpid()))
        self._writer = writer
        self._options = options
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._prefixes = ament_prefixes()
        self.subscribed: dict[str, Subscribed] = {}
        self._skipped: set[str] = set()
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)
        self._events = EventsOnly()
        self._wait_set: _rclpy.WaitSet | None = None
        self._pending: list[tuple[int, Connection, bytes]] = []
        self._after_stop = 0  # published and received after the stop: not written (drain)
        self._clock: SimClock | None = None
        self._clock_subscription: Subscription | None = None
        if options.use_sim_time:
            self._clock = SimClock()
            self._clock_subscription = self.create_subscription(
                Clock, CLOCK_TOPIC, _taken_by_the_record_loop, CLOCK_QOS,
                callback_group=self._events, raw=True,
            )
            self._renew_wait_set()
        self._discover()

    def record_until(self, stop: threading.Event) -> None:
        """Write every message as it comes, in bursts, until stop is set."""
        options = self._options
        now = time.monotonic()
        next_poll, next_flush = now + options.polling_interval_s, now + options.flush_interval_s
        while not stop.is_set():
            now = time.monotonic()
            if now >= next_poll:
                self._discover()
                self._executor.spin_once(timeout_sec=0.0)
                next_poll = now + options.polling_interval_s
            if now >= next_flush:
                flush_storage(self._writer)
                next_flush = now + options.flush_interval_s
            self._wait(min(next_poll - now, next_flush - now, STOP_POLL_S))
            burst = time.monotonic()
            if self._record_ready():
                time.sleep(max(0.0, burst + BURST_PERIOD_S - time.monotonic()))

    def drain(self) -> None:
        """Write what was published before the stop: a stop must not drop the tail of a run,
        nor record past it.

        Takes until no message published or received up to now came for DRAIN_QUIET_S (at
        most DRAIN_MAX_S), then writes every message still pending. A message both published
        and received later is dropped and counted: with a publisher that keeps going, waiting
        for quiet would hold the stop for DRAIN_MAX_S and add that much to the bag.
        """
        stop_ns = now_ns()
        now = time.monotonic()
        deadline, quiet_until = now + DRAIN_MAX_S, now + DRAIN_QUIET_S
        while (now := time.monotonic()) < min(deadline, quiet_until):
            self._wait(min(deadline, quiet_until) - now)
            if self._record_ready(published_by_ns=stop_ns):
                quiet_until = time.monotonic() + DRAIN_QUIET_S
        self._write_pending(None)
        if self._after_stop:
            self.get_logger().info(
                f'{self._after_stop} messages published and received after the stop, '
                'not recorded')

    def destroy_node(self) -> None:
        """Release the executor and the wait set with the node."""
        self._executor.shutdown()
        if self._wait_set is not None:
            self._wait_set.destroy_when_not_in_use()
        super().destroy_node()

    def _wait(self, timeout_s: float) -> None:
        """Block until a recorded subscription has a message, at most timeout_s."""
        wait_set = self._wait_set
        if wait_set is None:  # nothing subscribed yet (rcl refuses an empty wait set)
            time.sleep(max(0.0, timeout_s))
            return
        wait_set.clear_entities()
        for subscription in self._taken_subscriptions():
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(max(0, round(timeout_s * 1e9)))

    def _taken_subscriptions(self) -> list[Subscription]:
        """What the record loop takes from: every recorded topic, and /clock for its stamps."""
        recorded = [entry.subscription for entry in self.subscribed.values()]
        clock = [self._clock_subscription] if self._clock_subscription is not None else []
        return [*recorded, *clock]

    def _renew_wait_set(self) -> None:
        """A wait set sized for the subscriptions (rcl's are fixed-size)."""
        if self._wait_set is not None:
            self._wait_set.destroy_when_not_in_use()
        self._wait_set = _rclpy.WaitSet(len(self._taken_subscriptions()), 0, 0, 0, 0, 0,
                                        self.context.handle)

    def _record_ready(self, published_by_ns: int = sys.maxsize) -> int:
        """Take every queued message, write those received before the take; how many taken
        that were published or received by ``published_by_ns`` (system clock), the others
        dropped.

        A message received while the queues are being taken (after cutoff) waits for the next
        burst, so that the bag stays in receive order across topics and bursts. An rmw that
        reports no timestamps (0) has every message kept.
        """
        cutoff = now_ns()
        if self._clock is not None and self._clock_subscription is not None:
            # after the cutoff: every sample received before any message written is taken
            take_clock = self._clock_subscription.handle.take_message
            while (taken := take_clock(Clock, True)) is not None:
                self._clock.add(receive_stamp(taken[1]), taken[0])
        pending = self._pending
        before = len(pending)
        for entry in self.subscribed.values():
            take = entry.subscription.handle.take_message
            msg_type, connection = entry.subscription.msg_type, entry.connection
            while (taken := take(msg_type, True)) is not None:
                data, info = taken
                if (info['source_timestamp'] > published_by_ns
                        and info['received_timestamp'] > published_by_ns):
                    self._after_stop += 1
                    continue
                pending.append((receive_stamp(info), connection, data))
        taken_count = len(pending) - before
        if pending:
            self._write_pending(cutoff)
        return taken_count

    def _write_pending(self, cutoff: int | None) -> None:
        """Write the pending messages stamped up to cutoff (all if None), in stamp order."""
        pending = self._pending
        pending.sort(key=STAMP)
        end = len(pending) if cutoff is None else bisect_right(pending, cutoff, key=STAMP)
        write, clock = self._writer.write, self._clock
        for stamp, connection, data in pending[:end]:
            write(connection, stamp if clock is None else clock.at(stamp), data)
        if clock is not None and end:
            clock.forget_before(pending[end - 1][0])
        del pending[:end]

    def _wanted(self, topic: str) -> bool:
        if self._options.record_all:
            return not topic_or_service_is_hidden(topic)
        return topic in self._options.topics

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed:
                self._check_new_publishers(topic)
            elif topic not in self._skipped and self._wanted(topic):
                publishers = self.get_publishers_info_by_topic(topic)
                if publishers:
                    self._subscribe(topic, types, publishers)

    def _subscribe(
        self, topic: str, types: Sequence[str], publishers: Sequence[TopicEndpointInfo]
    ) -> None:
        msgtype = types[0]
        if len(types) > 1:
            self.get_logger().warning(f'{topic} has several types {list(types)}; using {msgtype}')
        try:
            msg_class = import_message_class(msgtype)
            ensure_registered(self._typestore, msgtype, self._prefixes)
        except TypeResolutionError as err:
            self.get_logger().error(f'not recording {topic}: {err}')
            self._skipped.add(topic)
            return
        offers = [p.qos_profile for p in publishers]
        connection = self._writer.add_connection(
            topic,
            msgtype,
            typestore=self._typestore,
            offered_qos_profiles=[bag_qos(o) for o in offers],
        )
        self._check_hash(topic, connection.digest, publishers)
        request = adapted_qos(offers)
        subscription = self.create_subscription(
            msg_class, topic, _taken_by_the_record_loop, request, callback_group=self._events,
            raw=True,
        )
        self.subscribed[topic] = Subscribed(
            subscription=subscription, connection=connection, request=request,
            publisher_count=len(publishers),
        )
        self._renew_wait_set()
        self.get_logger().info(f"Subscribed to topic '{topic}' ({msgtype})")

    def _check_hash(
        self, topic: str, digest: str, publishers: Sequence[TopicEndpointInfo]
    ) -> None:
        for publisher in publishers:
            advertised = str(publisher.topic_type_hash)
            if advertised.startswith('RIHS01_') and advertised != digest:
                self.get_logger().warning(
                    f'{topic}: definition hash {digest} in the bag differs from {advertised} '
                    f'advertised by {publisher.node_name}; the bag may not decode'
                )

    def _check_new_publishers(self, topic: str) -> None:
        entry = self.subscribed[topic]
        count = self.count_publishers(topic)
        if count == entry.publisher_count:
            return
        entry.publisher_count = count
        offers = [p.qos_profile for p in self.get_publishers_info_by_topic(topic)]
        if not matches(entry.request, offers):
            self.get_logger().warning(
                f'{topic}: a new publisher offers QoS the recording subscription '
                f'({entry.request.reliability.name}, {entry.request.durability.name}) '
                'cannot match; its messages are not recorded'
            )


# --- process -------------------------------------------------------------------------------


def install_stop_handlers() -> threading.Event:
    """An event set by SIGINT or SIGTERM (rclpy's own handlers are disabled)."""
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def record(options: RecordOptions, stop: threading.Event) -> dict[str, int]:
    """Record until stop is set; return the messages written per topic."""
    writer = Writer(options.output, version=BAG_VERSION, storage_plugin=options.storage)
    writer.open()
    try:
        spin_recorder(writer, options, stop)
    finally:
        close_writer(writer)
    return message_counts(writer)


def spin_recorder(writer: Writer, options: RecordOptions, stop: threading.Event) -> None:
    """Run a Recorder node on its own rclpy context until stop is set, then drain it."""
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Recorder(writer, options)
        node.record_until(stop)
        node.drain()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def default_output() -> Path:
    """rosbag2's default bag name: rosbag2_YYYY_MM_DD-HH_MM_SS."""
    return Path(datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S'))


def parse_args(argv: Sequence[str]) -> RecordOptions:
    """Command line (rosbag2's option names where they exist) -> RecordOptions."""
    parser = argparse.ArgumentParser(
        prog='ros2 run saip_tools record', description='Record topics into a rosbag2 bag.'
    )
    parser.add_argument('topics', nargs='*', help='topics to record')
    parser.add_argument('-a', '--all', action='store_true', help='record all visible topics')
    parser.add_argument('-o', '--output', type=Path, help='bag directory (must not exist)')
    parser.add_argument('-s', '--storage', choices=sorted(STORAGES), default='mcap')
    parser.add_argument(
        '-p', '--polling-interval', type=int, default=100, metavar='MS',
        help='graph polling period for late-appearing publishers, ms (default 100)',
    )
    parser.add_argument(
        '--flush-interval', type=float, default=1.0, metavar='S',
        help='close the open chunk and flush every S seconds (default 1.0)',
    )
    parser.add_argument(
        '--use-sim-time', action='store_true',
        help='stamp messages with the simulated time of /clock at their reception '
             '(default: the system clock)',
    )
    args = parser.parse_args(argv)
    if args.all == bool(args.topics):
        parser.error('give either topics or --all')
    if args.polling_interval <= 0 or args.flush_interval <= 0:
        parser.error(
            f'intervals must be positive: -p {args.polling_interval}, '
            f'--flush-interval {args.flush_interval}'
        )
    return RecordOptions(
        output=args.output or default_output(),
        topics=frozenset(args.topics),
        record_all=args.all,
        storage=STORAGES[args.storage],
        polling_interval_s=args.polling_interval / 1000,
        flush_interval_s=args.flush_interval,
        use_sim_time=args.use_sim_time,
    )


def report(options: RecordOptions, counts: dict[str, int]) -> None:
    """Print messages per topic, and the requested topics never seen."""
    print(f'Recorded {sum(counts.values())} messages to {options.output}')
    for topic, count in sorted(counts.items()):
        print(f'  {topic}: {count}')
    for topic in sorted(options.topics - counts.keys()):
        print(f'  {topic}: never discovered (no publisher)', file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; 0 after a clean stop, 1 if the bag cannot be created."""
    options = parse_args(sys.argv[1:] if argv is None else argv)
    stop = install_stop_handlers()
    try:
        counts = record(options, stop)
    except WriterError as err:
        print(f'saip_tools record: {err}', file=sys.stderr)
        return 1
    report(options, counts)
    return 0


if __name__ == '__main__':
    sys.exit(main())
