"""Tests of saip_tools.record: real publisher and recorder processes, bags read back.

Why: the recorder replaces rosbag2 in the embedded environment, so what matters is what a
reader gets: every published message, in order, decodable, with the definitions and offered
QoS that `ros2 bag play` and Foxglove need, whichever process starts first, and what is left
after a SIGKILL. Run as a script, this file is the publisher node the tests start.
"""

from __future__ import annotations

import argparse
import os
import signal
import sqlite3
import sys
import time
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, String

from saip_common.stamps import stamp_ns
from saip_tools.record import (
    BAG_VERSION,
    DRAIN_QUIET_S,
    TypeResolutionError,
    adapted_qos,
    ament_prefixes,
    ensure_registered,
    node_name,
)
from support.rosproc import PYTHON_M, GraphProbe, ProcessGroup, RosProcess, wait_until

if TYPE_CHECKING:
    from collections.abc import Iterator

COUNT = 150
RATE_HZ = 100.0
TOPICS = {
    '/chatter': 'std_msgs/msg/String',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/latched': 'std_msgs/msg/String',
}
PUBLISHER_NODE = 'recorder_test_publisher'
MCAP_MAGIC = b'\x89MCAP0\r\n'


# --- what a killed recorder left: the records of an MCAP file, read by mcap's stream reader --


@dataclass
class McapScan:
    """Records found in an MCAP file, in file order, up to the first truncated record."""

    schemas: dict[int, tuple[str, str, str]] = field(default_factory=dict)
    """id -> (name, encoding, definition text)."""
    channels: dict[int, tuple[str, int, str, dict[str, str]]] = field(default_factory=dict)
    """id -> (topic, schema id, message encoding, metadata)."""
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    """(channel id, log time ns, data)."""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    """name -> the metadata record's map (rosbag2 keeps its metadata as 'rosbag2')."""
    footer: bool = False

    def topic_data(self, topic: str) -> list[bytes]:
        """The data of topic's messages, in file order."""
        ids = {cid for cid, channel in self.channels.items() if channel[0] == topic}
        return [data for cid, _, data in self.messages if cid in ids]


def scan_mcap(path: Path) -> McapScan:
    """Every complete record of an MCAP file, also of one whose writer was killed (mcap's
    StreamReader reads record by record and stops at the truncated one; its summary-based
    readers need the footer a killed writer never wrote)."""
    scan = McapScan()
    if not path.exists() or path.read_bytes()[: len(MCAP_MAGIC)] != MCAP_MAGIC:
        return scan
    with path.open('rb') as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Schema):
                    scan.schemas[record.id] = (record.name, record.encoding, record.data.decode())
                elif isinstance(record, Channel):
                    scan.channels[record.id] = (record.topic, record.schema_id,
                                                record.message_encoding, dict(record.metadata))
                elif isinstance(record, Message):
                    scan.messages.append((record.channel_id, record.log_time, record.data))
                elif isinstance(record, Metadata):
                    scan.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    scan.footer = True
        except EndOfFile:
            pass  # the record a killed writer left half written
    return scan


# --- the publisher node (this file run as a script) -----------------------------------------


def publish_main(count: int, rate_hz: float) -> None:
    """Publish a latched String, then, once recorded, count Strings and JointStates."""
    rclpy.init()
    node = rclpy.create_node(PUBLISHER_NODE)
    chatter = node.create_publisher(String, '/chatter', QoSProfile(depth=count))
    joints = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    latched = node.create_publisher(
        String, '/latched', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    latched.publish(String(data='latched'))
    try:
        while min(chatter.get_subscription_count(), joints.get_subscription_count()) < 1:
            rclpy.spin_once(node, timeout_sec=0.05)
        for i in range(count):
            chatter.publish(String(data=f'chatter {i}'))
            joints.publish(JointState(name=['j1'], position=[float(i)]))
            time.sleep(1 / rate_hz)
        chatter.wait_for_all_acked(Duration(seconds=30))
        print(f'published {count}', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def saip_main(count: int) -> None:
    """Publish count saip_msgs/SaipState messages once recorded (needs the built package)."""
    from saip_msgs.msg import SaipState  # noqa: PLC0415 (only built by colcon, test skips without)

    rclpy.init()
    node = rclpy.create_node(PUBLISHER_NODE)
    state = node.create_publisher(SaipState, '/saip_state', QoSProfile(depth=count))
    try:
        while state.get_subscription_count() < 1:
            rclpy.spin_once(node, timeout_sec=0.05)
        for i in range(count):
            state.publish(SaipState(name=[f'j{j}' for j in range(7)], e_max=float(i)))
        state.wait_for_all_acked(Duration(seconds=30))
        print(f'published {count}', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def clock_main(ticks: int, gap_s: float) -> None:
    """A simulated clock: String 'before' with no /clock yet, then for k = 1..ticks /clock at
    k s and String 'k', each gap_s after the last (so the recorder receives them in order)."""
    rclpy.init()
    node = rclpy.create_node(PUBLISHER_NODE)
    clock = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    tick = node.create_publisher(String, '/tick', QoSProfile(depth=10))
    while min(clock.get_subscription_count(), tick.get_subscription_count()) < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
    tick.publish(String(data='before'))
    for k in range(1, ticks + 1):
        time.sleep(gap_s)
        clock.publish(Clock(clock=Time(sec=k)))
        time.sleep(gap_s)
        tick.publish(String(data=str(k)))
    tick.wait_for_all_acked(Duration(seconds=30))
    print('published', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def stamped_main(count: int, period_s: float) -> None:
    """A simulated 1 kHz cycle: for k = 1..count, /clock at k ms (best effort, as lwr_sim's)
    and a reliable JointState stamped k ms, one cycle every period_s of wall time."""
    rclpy.init()
    node = rclpy.create_node(PUBLISHER_NODE)
    clock = node.create_publisher(
        Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    joints = node.create_publisher(JointState, '/joint_states', QoSProfile(depth=10))
    while min(clock.get_subscription_count(), joints.get_subscription_count()) < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
    msg = JointState(name=[f'lwr_joint_{i}' for i in range(1, 8)], position=[0.1] * 7,
                     velocity=[0.0] * 7, effort=[0.0] * 7)
    slot = time.monotonic()
    for k in range(1, count + 1):
        stamp = Time(sec=k // 1000, nanosec=k % 1000 * 1_000_000)
        clock.publish(Clock(clock=stamp))
        msg.header.stamp = stamp
        joints.publish(msg)
        slot += period_s
        time.sleep(max(0.0, slot - time.monotonic()))
    joints.wait_for_all_acked(Duration(seconds=30))
    print('published', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def stream_main(rate_hz: float, seconds: float) -> None:
    """Stream load: JointState (stamped when sent) and a SaipState-sized array, each at
    rate_hz, best effort."""
    rclpy.init()
    node = rclpy.create_node(PUBLISHER_NODE)
    joints = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    state = node.create_publisher(Float64MultiArray, '/saip_state', qos_profile_sensor_data)
    names = [f'lwr_joint_{i}' for i in range(1, 8)]
    sent = [0]

    def tick() -> None:
        joints.publish(JointState(header=Header(stamp=node.get_clock().now().to_msg()),
                                  name=names, position=[0.1] * 7, velocity=[0.0] * 7,
                                  effort=[0.0] * 7))
        state.publish(Float64MultiArray(data=[0.5] * 40))
        sent[0] += 1

    while min(joints.get_subscription_count(), state.get_subscription_count()) < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.create_timer(1 / rate_hz, tick)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(f'published {sent[0]} per topic in {seconds} s', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


# --- helpers --------------------------------------------------------------------------------


def start_recorder(
    procs: ProcessGroup, bag: Path, *topics: str, storage: str = 'mcap',
    options: tuple[str, ...] = (),
) -> RosProcess:
    """A recorder process flushing every 0.2 s, so tests can watch the file grow."""
    argv = [*PYTHON_M, 'saip_tools.record', '-o', str(bag), '-s', storage,
            '--flush-interval', '0.2', *options, *topics]
    return procs.start('recorder', argv)


def start_publisher(procs: ProcessGroup, *args: str) -> RosProcess:
    """This file as the publisher node."""
    return procs.start('publisher', [sys.executable, __file__, *args])


def mcap_file(bag: Path) -> Path:
    """The MCAP file rosbags writes inside the bag directory."""
    return bag / f'{bag.name}.mcap'


def flushed_counts(bag: Path) -> dict[str, int]:
    """Messages per topic that a reader can already see in a bag being recorded."""
    if (db3 := bag / f'{bag.name}.db3').exists():
        query = 'SELECT t.name, count(*) FROM messages m JOIN topics t ON m.topic_id = t.id'
        try:
            with closing(sqlite3.connect(f'file:{db3}?mode=ro', uri=True)) as db:
                return dict(db.execute(f'{query} GROUP BY t.name').fetchall())
        except sqlite3.OperationalError:  # locked by the writer's commit, or not created yet
            return {}
    scan = scan_mcap(mcap_file(bag))
    return {channel[0]: len(scan.topic_data(channel[0])) for channel in scan.channels.values()}


def wait_until_recorded(bag: Path, counts: dict[str, int]) -> None:
    """Wait until the flushed part of the bag holds counts[topic] messages for each topic."""

    def recorded() -> bool:
        flushed = flushed_counts(bag)
        return all(flushed.get(topic, 0) >= n for topic, n in counts.items())

    wait_until(recorded, f'{counts} messages in {bag}')


def expected_messages(count: int) -> dict[str, list[object]]:
    """What the publisher sends, as (comparable) field values per topic."""
    return {
        '/chatter': [f'chatter {i}' for i in range(count)],
        '/joint_states': [[float(i)] for i in range(count)],
        '/latched': ['latched'],
    }


def comparable(msg: object) -> object:
    """The field the publisher varies."""
    return msg.data if hasattr(msg, 'data') else msg.position.tolist()


def record_full_run(tmp_path: Path, recorder_first: bool, storage: str = 'mcap') -> Path:
    """Record one publisher run, starting recorder or publisher first; stop with SIGINT."""
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        if recorder_first:
            recorder = start_recorder(procs, bag, *TOPICS, storage=storage)
            graph.wait_for_node(node_name(recorder.pid))
            publisher = start_publisher(procs, 'publish', str(COUNT), str(RATE_HZ))
        else:
            publisher = start_publisher(procs, 'publish', str(COUNT), str(RATE_HZ))
            graph.wait_for_publisher('/latched')
            recorder = start_recorder(procs, bag, *TOPICS, storage=storage)
        publisher.wait_for_output(f'published {COUNT}')
        wait_until_recorded(bag, {'/chatter': COUNT, '/joint_states': COUNT, '/latched': 1})
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
        assert f'/chatter: {COUNT}' in recorder.output()
    return bag


def check_bag(bag: Path) -> None:
    """Every message, in order, decodable; types, definitions and offered QoS recorded."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    expected = expected_messages(COUNT)
    with Reader(bag) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        got: dict[str, list[object]] = {t: [] for t in TOPICS}
        for conn, _, data in reader.messages():
            got[conn.topic].append(comparable(typestore.deserialize_cdr(data, conn.msgtype)))
        assert got == expected
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert qos['/joint_states'].reliability == QosReliability.BEST_EFFORT
    assert qos['/chatter'].reliability == QosReliability.RELIABLE
    assert qos['/latched'].durability == QosDurability.TRANSIENT_LOCAL
    metadata = (bag / 'metadata.yaml').read_text()
    assert f'version: {BAG_VERSION}' in metadata
    assert '  ros_distro: jazzy\n' in metadata
    assert stored_metadata(bag)['ros_distro'] == 'jazzy'  # the storage's own copy
    if mcap_file(bag).exists():
        check_mcap_records(scan_mcap(mcap_file(bag)))


def stored_metadata(bag: Path) -> dict[str, object]:
    """The bag's metadata as its storage file holds it (what rosbag2 reads without
    metadata.yaml): the MCAP 'rosbag2' record, or the sqlite3 metadata table."""
    if mcap_file(bag).exists():
        text = scan_mcap(mcap_file(bag)).metadata['rosbag2']['serialized_metadata']
    else:
        with closing(sqlite3.connect(bag / f'{bag.name}.db3')) as db:
            (text,) = db.execute('SELECT metadata FROM metadata').fetchone()
    return yaml.safe_load(text)


def check_mcap_records(scan: McapScan) -> None:
    """ros2 profile: ros2msg schemas with nested definitions, cdr channels with QoS."""
    schemas = {name: (encoding, text) for name, encoding, text in scan.schemas.values()}
    encoding, joint_state = schemas['sensor_msgs/msg/JointState']
    assert encoding == 'ros2msg'
    for line in ('std_msgs/Header header', 'float64[] position', 'MSG: std_msgs/Header',
                 'MSG: builtin_interfaces/Time', 'int32 sec'):
        assert line in joint_state
    for _, _, message_encoding, metadata in scan.channels.values():
        assert message_encoding == 'cdr'
        assert 'reliability:' in metadata['offered_qos_profiles']


# --- tests ----------------------------------------------------------------------------------


def test_recorder_started_before_publisher_discovers_it_late(tmp_path: Path) -> None:
    check_bag(record_full_run(tmp_path, recorder_first=True))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_recorder_started_after_publisher_gets_all_and_the_latched_one(
    tmp_path: Path, storage: str
) -> None:
    bag = record_full_run(tmp_path, recorder_first=False, storage=storage)
    assert f'storage_identifier: {storage}' in (bag / 'metadata.yaml').read_text()
    check_bag(bag)


def test_sigkill_leaves_every_flushed_chunk_readable(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs:
        recorder = start_recorder(procs, bag, *TOPICS)
        publisher = start_publisher(procs, 'publish', str(COUNT), str(RATE_HZ))
        publisher.wait_for_output(f'published {COUNT}')
        wait_until_recorded(bag, {'/chatter': COUNT, '/joint_states': COUNT, '/latched': 1})
        recorder.kill()
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(FileNotFoundError):
        Reader(bag)
    with pytest.raises(ReaderError), Reader(mcap_file(bag)):
        pass
    scan = scan_mcap(mcap_file(bag))
    assert not scan.footer
    check_mcap_records(scan)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for topic, values in expected_messages(COUNT).items():
        decoded = [typestore.deserialize_cdr(d, TOPICS[topic]) for d in scan.topic_data(topic)]
        assert [comparable(m) for m in decoded] == values


INNER_MSG = """\
# A nested custom type.
float64 x_m   # position, m
string label
"""
OUTER_MSG = """\
# Like saip_msgs/SaipState: a header, nested custom types, constants.
uint8 MODE_IDLE=0
uint8 MODE_RUN=1
std_msgs/Header header
uint8 mode
Inner best
Inner[] history
float64[7] q_rad
"""


def write_msg_prefix(prefix: Path, files: dict[str, str]) -> None:
    """An ament prefix with share/<pkg>/msg/<Name>.msg for each 'pkg/msg/Name'."""
    for msgtype, text in files.items():
        pkg, _, name = msgtype.split('/')
        path = prefix / 'share' / pkg / 'msg' / f'{name}.msg'
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_custom_type_from_msg_files_is_embedded_and_decodes(tmp_path: Path) -> None:
    prefix = tmp_path / 'prefix'
    write_msg_prefix(prefix, {'demo_msgs/msg/Inner': INNER_MSG, 'demo_msgs/msg/Outer': OUTER_MSG})
    typestore = get_typestore(Stores.ROS2_JAZZY)
    ensure_registered(typestore, 'demo_msgs/msg/Outer', [tmp_path / 'elsewhere', prefix])
    outer, inner = typestore.types['demo_msgs/msg/Outer'], typestore.types['demo_msgs/msg/Inner']
    header = typestore.types['std_msgs/msg/Header']
    stamp = typestore.types['builtin_interfaces/msg/Time']
    messages = [
        outer(header(stamp(i, 0), 'world'), outer.MODE_RUN, inner(0.5 * i, f'best {i}'),
              [inner(float(j), f'h{j}') for j in range(i)], np.full(7, 0.1 * i))
        for i in range(3)
    ]
    bag = tmp_path / 'bag'
    with Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/saip_state', 'demo_msgs/msg/Outer', typestore=typestore)
        for i, msg in enumerate(messages):
            writer.write(conn, i, typestore.serialize_cdr(msg, 'demo_msgs/msg/Outer'))
    with Reader(bag) as reader:
        decoded = [typestore.deserialize_cdr(d, 'demo_msgs/msg/Outer') for _, _, d in
                   reader.messages()]
    assert [m.best.label for m in decoded] == ['best 0', 'best 1', 'best 2']
    assert [len(m.history) for m in decoded] == [0, 1, 2]
    name, encoding, text = scan_mcap(mcap_file(bag)).schemas[1]
    assert (name, encoding) == ('demo_msgs/msg/Outer', 'ros2msg')
    for line in ('uint8 MODE_RUN=1', 'demo_msgs/Inner[] history', 'float64[7] q_rad',
                 'MSG: demo_msgs/Inner', 'float64 x_m', 'MSG: std_msgs/Header'):
        assert line in text


def test_saip_state_is_recorded_with_the_definition_its_publisher_advertises(
    tmp_path: Path,
) -> None:
    pytest.importorskip('saip_msgs.msg', reason='saip_msgs not built and sourced')
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs:
        recorder = start_recorder(procs, bag, '/saip_state')
        publisher = start_publisher(procs, 'saip', '50', '0')
        publisher.wait_for_output('published 50')
        wait_until_recorded(bag, {'/saip_state': 50})
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
    assert 'differs' not in recorder.output()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    ensure_registered(typestore, 'saip_msgs/msg/SaipState', ament_prefixes())
    with Reader(bag) as reader:
        values = [typestore.deserialize_cdr(d, c.msgtype).e_max for c, _, d in reader.messages()]
    assert values == [float(i) for i in range(50)]


def test_missing_nested_msg_file_is_named(tmp_path: Path) -> None:
    write_msg_prefix(tmp_path, {'demo_msgs/msg/Outer': OUTER_MSG})
    with pytest.raises(TypeResolutionError, match='demo_msgs/msg/Inner'):
        ensure_registered(get_typestore(Stores.ROS2_JAZZY), 'demo_msgs/msg/Outer', [tmp_path])


RELIABLE, BEST_EFFORT = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
LATCHED, VOLATILE = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


@pytest.mark.parametrize(
    ('offers', 'reliability', 'durability'),
    [
        ([(RELIABLE, VOLATILE)], RELIABLE, VOLATILE),
        ([(RELIABLE, LATCHED)], RELIABLE, LATCHED),
        ([(BEST_EFFORT, VOLATILE)], BEST_EFFORT, VOLATILE),
        ([(RELIABLE, LATCHED), (BEST_EFFORT, LATCHED)], BEST_EFFORT, LATCHED),
        ([(RELIABLE, LATCHED), (RELIABLE, VOLATILE)], RELIABLE, VOLATILE),
    ],
)
def test_adapted_qos_matches_every_offer(
    offers: list[tuple[ReliabilityPolicy, DurabilityPolicy]],
    reliability: ReliabilityPolicy,
    durability: DurabilityPolicy,
) -> None:
    profiles = [QoSProfile(depth=10, reliability=r, durability=d) for r, d in offers]
    request = adapted_qos(profiles)
    assert (request.reliability, request.durability) == (reliability, durability)
    assert request.depth >= 1000


def test_a_1khz_stream_is_written_in_receive_order_stamped_on_arrival(tmp_path: Path) -> None:
    """The recorder takes its queues in bursts: the bag must still be in receive order
    across topics (file order, as a streaming reader sees it), and each message stamped
    when it arrived, not when its burst was taken."""
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs:
        recorder = start_recorder(procs, bag, '/joint_states', '/saip_state')
        publisher = start_publisher(procs, 'stream', '1000', '2')
        publisher.wait_for_output('published', timeout_s=60)
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
    scan = scan_mcap(mcap_file(bag))
    log_times = np.array([log_time for _, log_time, _ in scan.messages])
    assert len(scan.topic_data('/saip_state')) > 1000
    assert np.all(np.diff(log_times) >= 0), 'the bag is not in receive order'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    joint_ids = {cid for cid, channel in scan.channels.items() if channel[0] == '/joint_states'}
    delays = []
    for cid, log_time, data in scan.messages:
        if cid in joint_ids:
            stamp = typestore.deserialize_cdr(data, 'sensor_msgs/msg/JointState').header.stamp
            delays.append(log_time - stamp_ns(stamp))
    assert len(delays) > 1000
    # sent to received: ~0.1 ms; a burst's take comes up to 10 ms (BURST_PERIOD_S) later
    assert np.median(delays) < 2e6, f'median {np.median(delays) / 1e6:.2f} ms after sending'


def test_a_stop_while_the_topics_keep_going_writes_up_to_the_stop_and_no_further(
    tmp_path: Path,
) -> None:
    """A run's recorder is stopped while the loop still publishes: the bag keeps what was sent
    up to the signal, and nothing sent after the recorder saw it. (Waiting for the topics to
    fall quiet held such a stop for DRAIN_MAX_S, 5 s, and recorded all of it.)"""
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs:
        recorder = start_recorder(procs, bag, '/joint_states', '/saip_state')
        publisher = start_publisher(procs, 'stream', '1000', '60')
        wait_until_recorded(bag, {'/joint_states': 500})
        signalled_ns = time.time_ns()
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
        exited_ns = time.time_ns()
        assert publisher.running(), 'the publisher must outlast the stop'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        sent_ns = [stamp_ns(typestore.deserialize_cdr(data, conn.msgtype).header.stamp)
                   for conn, _, data in reader.messages()
                   if conn.topic == '/joint_states']
    # each message is stamped as it is sent, 1 ms apart: the newest one written was sent
    # around the signal (the recorder sees it within a burst, 10 ms, on an idle machine; the
    # quiet-time rule wrote DRAIN_MAX_S past it; the bounds leave room for a loaded one), and
    # at least the drain's quiet time before the recorder exited
    newest_ms = (max(sent_ns) - signalled_ns) / 1e6
    assert -500.0 <= newest_ms <= 1000.0, f'the newest written sent {newest_ms:.0f} ms after'
    assert max(sent_ns) <= exited_ns - round(DRAIN_QUIET_S * 1e9)
    assert 'received after the stop, not recorded' in recorder.output()


@pytest.mark.parametrize('use_sim_time', [True, False])
def test_record_timestamps_are_on_the_sim_clock_with_use_sim_time(
    tmp_path: Path, use_sim_time: bool
) -> None:
    """--use-sim-time: each message at the simulated time of the last /clock received before
    it (0 before the first); without it, when it arrived on the system clock."""
    ticks, bag = 5, tmp_path / 'bag'
    started = time.time_ns()
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        # /clock recorded too: the publisher waits for a reader of it either way
        recorder = start_recorder(procs, bag, '/tick', '/clock',
                                  options=('--use-sim-time',) if use_sim_time else ())
        graph.wait_for_node(node_name(recorder.pid))
        publisher = start_publisher(procs, 'clock', str(ticks), '0.05')
        publisher.wait_for_output('published', timeout_s=60)
        wait_until_recorded(bag, {'/tick': ticks + 1})
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
    ended = time.time_ns()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        ticks_only = [c for c in reader.connections if c.topic == '/tick']
        stamps = {typestore.deserialize_cdr(data, conn.msgtype).data: t
                  for conn, t, data in reader.messages(connections=ticks_only)}
    assert list(stamps) == ['before', *(str(k) for k in range(1, ticks + 1))]
    if use_sim_time:
        assert stamps == {'before': 0, **{str(k): k * 10**9 for k in range(1, ticks + 1)}}
    else:
        assert all(started <= t <= ended for t in stamps.values())


STALL_S = 0.3
STAMPED_CYCLES = 2000


def test_a_stalled_recorder_loses_no_sample_and_no_place_on_the_timeline(
    tmp_path: Path,
) -> None:
    """A recorder that gets no CPU for STALL_S (SIGSTOP: what a loaded machine does to it) while
    a 1 kHz cycle publishes /clock (best effort) and a stamped reliable topic: no /clock sample
    is lost and every message is where its stamp says on the bag's timeline. With Fast DDS'
    default shared-memory transport (a 512-message port, a 512 KiB segment) 600 messages
    overflow it: ~45 of each topic are dropped, /clock's for good, and the reliable ones are
    lost or repaired much later (seen: 1955 of 2000 recorded).
    config/fastdds.xml, which env.sh sets, sizes the transport for such a stall."""
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        recorder = start_recorder(procs, bag, '/joint_states', '/clock',
                                  options=('--use-sim-time',))
        graph.wait_for_node(node_name(recorder.pid))
        publisher = start_publisher(procs, 'stamped', str(STAMPED_CYCLES), '0.001')
        wait_until_recorded(bag, {'/joint_states': 100})
        recorder.send(signal.SIGSTOP)
        time.sleep(STALL_S)
        recorder.send(signal.SIGCONT)
        publisher.wait_for_output('published', timeout_s=60)  # every sample acknowledged
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0, recorder.output()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    cycles: dict[str, list[int]] = {'/clock': [], '/joint_states': []}
    lags = []
    with Reader(bag) as reader:
        for conn, t, data in reader.messages():
            msg = typestore.deserialize_cdr(data, conn.msgtype)
            stamp = msg.clock if conn.topic == '/clock' else msg.header.stamp
            cycles[conn.topic].append(stamp_ns(stamp) // 1_000_000)
            if conn.topic == '/joint_states':
                lags.append(t - stamp_ns(stamp))
    for topic, recorded in cycles.items():
        # from the first one recorded (discovery may lose the very first) to the last: all
        assert recorded == list(range(recorded[0], STAMPED_CYCLES + 1)), (
            f'{topic}: {STAMPED_CYCLES + 1 - recorded[0] - len(recorded)} missing')
        assert recorded[0] < 50, topic
    # a state is recorded at the /clock received before it: its own, or one cycle earlier
    assert max(lags) <= 1_000_000, f'{sum(lag > 1_000_000 for lag in lags)} late, max {max(lags)}'


@pytest.fixture
def bench_env() -> Iterator[None]:
    """Only with HARNESS_BENCH=1: the benchmark takes ~15 s and prints figures."""
    if os.environ.get('HARNESS_BENCH') != '1':
        pytest.skip('set HARNESS_BENCH=1 to measure recorder throughput')
    yield


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


@pytest.mark.usefixtures('bench_env')
def test_bench_recorder_keeps_up_with_two_1khz_streams(tmp_path: Path) -> None:
    seconds = 10.0
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path) as procs:
        recorder = start_recorder(procs, bag, '/joint_states', '/saip_state')
        publisher = start_publisher(procs, 'stream', '1000', str(seconds))
        publisher.wait_for_output('published', timeout_s=60)
        cpu = cpu_seconds(recorder.pid)
        recorder.send(signal.SIGINT)
        assert recorder.wait() == 0
    sent = int(publisher.output().split('published ')[1].split()[0])
    with Reader(bag) as reader:
        got = {c.topic: c.msgcount for c in reader.connections}
    print(f'\nsent {sent} per topic ({sent / seconds:.0f} Hz); recorded {got}; '
          f'recorder CPU {cpu:.1f} s over ~{seconds:.0f} s')
    assert min(got.values()) >= 0.99 * sent


def main() -> None:
    """`python test_recorder.py publish COUNT RATE_HZ | stream RATE_HZ SECONDS | saip COUNT 0 |
    clock TICKS GAP_S | stamped COUNT PERIOD_S`."""
    parser = argparse.ArgumentParser()
    parser.add_argument('mode', choices=['publish', 'stream', 'saip', 'clock', 'stamped'])
    parser.add_argument('a', type=float)
    parser.add_argument('b', type=float)
    args = parser.parse_args()
    if args.mode == 'publish':
        publish_main(int(args.a), args.b)
    elif args.mode == 'saip':
        saip_main(int(args.a))
    elif args.mode == 'clock':
        clock_main(int(args.a), args.b)
    elif args.mode == 'stamped':
        stamped_main(int(args.a), args.b)
    else:
        stream_main(args.a, args.b)


if __name__ == '__main__':
    main()
