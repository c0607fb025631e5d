"""``ros2 topic list | info | echo | hz | pub`` of the embedded ``ros2`` stand-in.

Why: these are the verbs a ROS user reaches for first, and the PyPI wheels have no ros2cli.
Command lines, output and exit codes follow ros2cli's (Jazzy) for the options below; messages
are printed and read by `tools.message_yaml` (rosidl_runtime_py's conversions, written on
rclpy's message introspection)::

    ros2 topic list [-t] [-c] [--include-hidden-topics]
    ros2 topic info TOPIC [-v]
    ros2 topic echo TOPIC [TYPE] [--once] [--field A.B] [--no-arr] [--no-str]
                    [-l N | -f] [--flow-style]
    ros2 topic hz TOPIC [-w WINDOW]
    ros2 topic pub TOPIC TYPE [VALUES] [-r RATE] [-1 | -t TIMES] [-p N] [-w N]
                   [--keep-alive S] [-n NODE]

Where it differs from ros2cli (README, "Running the nodes by hand"): there is no daemon, so
``list`` discovers the graph anew each time (at least ``--spin-time``, 1.5 s, and until
nothing new appeared for 0.5 s), and ``info``, ``echo`` and ``hz`` wait for the named topic
(at most ``--spin-time``, 5 s); ``pub`` waits until its last message is acknowledged
(reliable, depth 10); ``hz`` measures on the messages' source timestamps (the system clock, never
simulated time); ``echo`` and ``hz`` subscribe with the QoS the recorder uses (reliable only
if every publisher is, depth 1000).
"""

from __future__ import annotations

import argparse
import bisect
import math
import os
import signal
import threading
import time
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import rclpy
import yaml
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from saip_tools.record import TypeResolutionError, adapted_qos, import_message_class
from tools.message_yaml import MessageFieldError, is_message, message_to_yaml, set_message_fields

if TYPE_CHECKING:
    from collections.abc import Sequence
    from types import TracebackType

    from rclpy.node import Node

# ros2cli waits 0.5 s without a daemon; this shim never has one, and with discovery on
# localhost a fresh participant may see a running one only at that one's next periodic
# announcement (docs/performance.md, "Discovery on localhost"): every second with the
# workspace's profile (config/fastdds.xml). So one period and a half: beside two publishers,
# none of 30 listings at 1.2 s and of 15 at 1.5 s missed one, 1 of 15 at 1.0 s, 8 of 15
# at 0.3 s.
DISCOVERY_S = 1.5
TOPIC_WAIT_S = 5.0  # longest wait for a named topic to be discovered (info, echo, hz)
SETTLE_S = 0.5
SETTLE_MAX_S = 4.0
TRUNCATE_LENGTH = 128  # ros2cli's default --truncate-length
HZ_WINDOW = 10000  # ros2cli's default --window
HZ_REPORT_S = 1.0
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name for an endpoint whose node is not known yet
# Reliable with a history that holds what is not yet acknowledged: at -r 50 on a loaded
# machine a depth of 1 replaced a sample before its subscriber had it.
PUB_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ACK_WAIT_S = 5.0  # after the last message, at most this long for every subscriber to have it


class TopicError(Exception):
    """A command failed; the message is printed to stderr and the exit code is 1."""


class TopicNode:
    """A hidden node on its own context, with an executor, for one command."""

    def __init__(self, name: str | None = None) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node: Node = rclpy.create_node(
            name or f'_ros2cli_{os.getpid()}', context=self.context,
            start_parameter_services=False, enable_rosout=False,
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> TopicNode:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin(self, until: float | None = None, done: list[bool] | None = None) -> None:
        """Serve callbacks until the monotonic time ``until`` (None: forever), or until
        ``done`` holds True, or Ctrl-C.

        Ctrl-C sets a flag the loop looks at every 0.1 s, instead of raising
        KeyboardInterrupt wherever the main thread is: once in a clean-clone CI run, ``topic
        hz`` went on reporting for 10 s after its SIGINT, as if the interrupt had been
        swallowed inside the executor (where, not found)."""
        interrupted = threading.Event()
        previous = signal.signal(signal.SIGINT, lambda _sig, _frame: interrupted.set())
        try:
            while self.context.ok() and not interrupted.is_set() and not (done and done[0]):
                left = None if until is None else until - time.monotonic()
                if left is not None and left <= 0:
                    return
                self.executor.spin_once(timeout_sec=0.1 if left is None else min(left, 0.1))
        except (KeyboardInterrupt, ExternalShutdownException):
            interrupted.set()
        finally:
            signal.signal(signal.SIGINT, previous)
        if interrupted.is_set() and done is not None:
            done[0] = True

    def discover(self, spin_time_s: float) -> list[tuple[str, list[str]]]:
        """The graph's topics and types after at least spin_time_s, and once nothing new was
        discovered for SETTLE_S (at most SETTLE_MAX_S more): discovery takes longer than
        ros2cli's 0.5 s on a loaded machine, and this shim has no daemon that already knows."""
        start = time.monotonic()
        seen = sorted(self.node.get_topic_names_and_types())
        changed = start
        while (now := time.monotonic()) < start + spin_time_s + SETTLE_MAX_S:
            if now >= start + spin_time_s and now >= changed + SETTLE_S:
                break
            time.sleep(0.05)
            current = sorted(self.node.get_topic_names_and_types())
            if current != seen:
                seen, changed = current, time.monotonic()
        return seen

    def topic_types(self, topic: str) -> list[str] | None:
        """The types advertised on topic, None if the graph does not know it."""
        return dict(self.node.get_topic_names_and_types()).get(topic)

    def wait_for_types(self, topic: str, timeout_s: float) -> list[str] | None:
        """The types of topic once the graph knows it; None if it did not within timeout_s."""
        deadline = time.monotonic() + timeout_s
        while (types := self.topic_types(topic)) is None and time.monotonic() < deadline:
            time.sleep(0.05)
        return types

    def wait_for_type(self, topic: str, timeout_s: float) -> str:
        """The one type of topic, once the graph knows it (at most timeout_s)."""
        types = self.wait_for_types(topic, timeout_s)
        if types is None:
            msg = 'Could not determine the type for the passed topic'
            raise TopicError(msg)
        if len(types) > 1:
            msg = (f"Cannot echo topic '{topic}', as it contains more than one type: "
                   f"[{', '.join(types)}]")
            raise TopicError(msg)
        return types[0]


def absolute_topic(name: str) -> str:
    """'chatter' -> '/chatter' (the shim's node lives in the root namespace)."""
    return name if name.startswith('/') else f'/{name}'


def message_class(msgtype: str) -> type:
    """The generated class of 'pkg/msg/Name' (or 'pkg/Name')."""
    parts = msgtype.split('/')
    if len(parts) == 2:  # ros2cli accepts the short form
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        msg = 'The passed message type is invalid'
        raise TopicError(msg)
    try:
        return import_message_class('/'.join(parts))
    except TypeResolutionError as err:
        raise TopicError(str(err)) from None


# --- list, info ------------------------------------------------------------------------------


def topic_list(args: argparse.Namespace) -> int:
    """Topic names (sorted), with -t their types, with -c only how many."""
    with TopicNode() as t:
        topics = [(name, types) for name, types in t.discover(args.spin_time)
                  if args.include_hidden_topics or not topic_or_service_is_hidden(name)]
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def wait_until_named(t: TopicNode, topic: str, timeout_s: float) -> None:
    """Wait (at most timeout_s) until every endpoint of topic has its node's name."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(
        info.node_name == UNKNOWN_NODE
        for info in (*t.node.get_publishers_info_by_topic(topic),
                     *t.node.get_subscriptions_info_by_topic(topic))
    ):
        time.sleep(0.05)


def topic_info(args: argparse.Namespace) -> int:
    """Type and endpoint counts of one topic; with -v every endpoint and its QoS."""
    topic = absolute_topic(args.topic_name)
    end = '\n\n' if args.verbose else '\n'
    with TopicNode() as t:
        types = t.wait_for_types(topic, args.spin_time)
        if types is None:
            msg = f"Unknown topic '{topic}'"
            raise TopicError(msg)
        print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
        if args.verbose:  # an endpoint can be discovered before its node's name
            wait_until_named(t, topic, args.spin_time)
        publishers = t.node.get_publishers_info_by_topic(topic)
        print(f'Publisher count: {len(publishers)}', end=end)
        if args.verbose:
            for info in publishers:
                print(info, end=end)
        subscriptions = t.node.get_subscriptions_info_by_topic(topic)
        print(f'Subscription count: {len(subscriptions)}', end=end)
        if args.verbose:
            for info in subscriptions:
                print(info, end=end)
    return 0


# --- echo, hz --------------------------------------------------------------------------------


def subscribe_qos(t: TopicNode, topic: str) -> QoSProfile:
    """QoS that every current publisher of topic can serve (best effort if any one is)."""
    offers = [info.qos_profile for info in t.node.get_publishers_info_by_topic(topic)]
    return adapted_qos(offers) if offers else QoSProfile(depth=HZ_WINDOW)


def field_of(msg: Any, path: Sequence[str]) -> Any:
    """The nested field at path (``--field a.b``), as ros2cli: getattr one name at a time."""
    value = msg
    for name in path:
        try:
            value = getattr(value, name)
        except AttributeError as err:
            msg_text = f"Invalid field '{'.'.join(path)}': {err}"
            raise TopicError(msg_text) from None
    return value


def echo_text(value: Any, args: argparse.Namespace) -> str:
    """What ros2 topic echo prints for one message (or field), separator included."""
    if not is_message(value):  # a field that is not a message: Python's str, as ros2cli
        return f'{value}\n---'
    truncate = None if args.full_length else args.truncate_length
    return message_to_yaml(value, truncate_length=truncate, no_arr=args.no_arr,
                           no_str=args.no_str, flow_style=args.flow_style) + '---'


def topic_echo(args: argparse.Namespace) -> int:
    """Print each message as YAML followed by ``---``; with --once only the first."""
    topic = absolute_topic(args.topic_name)
    path = [name for name in (args.field or '').split('.') if name]
    with TopicNode() as t:
        msgtype = args.message_type or t.wait_for_type(topic, args.spin_time)
        done = [False]
        failure: list[TopicError] = []

        def on_message(msg: Any) -> None:
            if done[0]:
                return
            try:
                print(echo_text(field_of(msg, path), args), flush=True)
            except TopicError as err:
                failure.append(err)
                done[0] = True
                return
            done[0] = args.once

        t.node.create_subscription(message_class(msgtype), topic, on_message,
                                   subscribe_qos(t, topic))
        t.spin(done=done)
    if failure:
        raise failure[0]
    return 0


def rate_line(gaps_s: Sequence[float]) -> str:
    """ros2cli hz's two report lines over the inter-arrival gaps of its window."""
    n = len(gaps_s)
    mean = sum(gaps_s) / n
    rate = 1.0 / mean if mean > 0 else 0.0
    std_dev = math.sqrt(sum((g - mean) ** 2 for g in gaps_s) / n)
    return (f'average rate: {rate:.3f}\n'
            f'\tmin: {min(gaps_s):.3f}s max: {max(gaps_s):.3f}s std dev: {std_dev:.5f}s '
            f'window: {n + 1}')


def topic_hz(args: argparse.Namespace) -> int:
    """Every second, the rate over the last --window messages, by when they were published.

    Why source timestamps, not reception times (ros2cli's): samples a reliable writer sent
    before the new reader had matched it are repaired at the writer's next heartbeat, up to
    3 s later, and arrive in a burst; on reception times a 20 Hz publisher then read 30.6 Hz
    (a clean-clone CI run). Kept in publication order, so several publishers add up."""
    topic = absolute_topic(args.topic_name)
    if args.window < 2:
        msg = f'--window must be at least 2, got {args.window}'
        raise TopicError(msg)
    with TopicNode() as t:
        msgtype = t.wait_for_type(topic, args.spin_time)
        published_ns: list[int] = []  # the window, ascending
        reported = [0]

        def on_message(_raw: bytes, info: Any) -> None:
            bisect.insort(published_ns, info['source_timestamp'] or time.time_ns())
            if len(published_ns) > args.window:
                del published_ns[0]

        def report() -> None:
            if len(published_ns) < 2 or reported[0] == published_ns[-1]:
                return  # nothing new since the last report: ros2cli prints nothing either
            reported[0] = published_ns[-1]
            gaps = [(b - a) / 1e9 for a, b in pairwise(published_ns)]
            print(rate_line(gaps), flush=True)

        t.node.create_subscription(message_class(msgtype), topic, on_message,
                                   subscribe_qos(t, topic), raw=True)
        t.node.create_timer(HZ_REPORT_S, report)
        t.spin()
    return 0


# --- pub -------------------------------------------------------------------------------------


def parse_values(text: str) -> dict[str, Any]:
    """The YAML mapping of ``ros2 topic pub``'s VALUES argument."""
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as err:
        msg = f'The passed value is not valid YAML: {err}'
        raise TopicError(msg) from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        msg = 'The passed value needs to be a dictionary in YAML format'
        raise TopicError(msg)
    return values


def topic_pub(args: argparse.Namespace) -> int:
    """Publish the message at --rate (1 Hz), --once, or --times N, printing each."""
    if args.rate <= 0:
        msg = f'rate must be positive, got {args.rate}'
        raise TopicError(msg)
    topic = absolute_topic(args.topic_name)
    cls = message_class(args.message_type)
    values = parse_values(args.values)
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    with TopicNode(args.node_name) as t:
        now = lambda: t.node.get_clock().now().to_msg()  # noqa: E731

        def build() -> Any:
            msg = cls()
            try:
                set_message_fields(msg, values, now)
            except MessageFieldError as err:
                raise TopicError(f'Failed to populate field: {err}') from None
            return msg

        build()  # a bad VALUES fails before anything is published
        publisher = t.node.create_publisher(cls, topic, PUB_QOS)
        done = [False]
        if wait_for:
            print(f'Waiting for at least {wait_for} matching subscription(s)...', flush=True)
            while not done[0] and publisher.get_subscription_count() < wait_for:
                t.spin(until=time.monotonic() + 0.1, done=done)
        if done[0]:
            return 0
        print('publisher: beginning loop', flush=True)
        count = [0]

        def publish() -> None:
            msg = build()
            publisher.publish(msg)
            count[0] += 1
            if count[0] % args.print == 0:
                print(f'publishing #{count[0]}: {msg!r}\n', flush=True)
            if times and count[0] >= times:
                done[0] = True

        publish()
        if not done[0]:
            timer = t.node.create_timer(1.0 / args.rate, publish)
            t.spin(done=done)
            timer.cancel()
        publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))
        t.spin(until=time.monotonic() + args.keep_alive)
    return 0


# --- command line ----------------------------------------------------------------------------


def add_spin_time(parser: argparse.ArgumentParser, named_topic: bool = True) -> None:
    default = TOPIC_WAIT_S if named_topic else DISCOVERY_S
    what = 'longest wait for the topic' if named_topic else 'discovery time'
    parser.add_argument(
        '--spin-time', type=float, default=default, metavar='S',
        help=f'{what} in seconds (no daemon here; default {default:g})',
    )


def topic_parser() -> argparse.ArgumentParser:
    """Parser of ``ros2 topic list|info|echo|hz|pub`` with ros2cli's option names."""
    parser = argparse.ArgumentParser(prog='ros2 topic')
    verbs = parser.add_subparsers(dest='verb', required=True)

    sub = verbs.add_parser('list', help='Output a list of available topics')
    sub.set_defaults(handler=topic_list)
    sub.add_argument('-t', '--show-types', action='store_true')
    sub.add_argument('-c', '--count-topics', action='store_true')
    sub.add_argument('--include-hidden-topics', action='store_true')
    add_spin_time(sub, named_topic=False)

    sub = verbs.add_parser('info', help='Print information about a topic')
    sub.set_defaults(handler=topic_info)
    sub.add_argument('topic_name')
    sub.add_argument('-v', '--verbose', action='store_true')
    add_spin_time(sub)

    sub = verbs.add_parser('echo', help='Output messages from a topic')
    sub.set_defaults(handler=topic_echo)
    sub.add_argument('topic_name')
    sub.add_argument('message_type', nargs='?')
    sub.add_argument('--once', action='store_true', help='print the first message and exit')
    sub.add_argument('--field', help="only this field, e.g. 'header.stamp'")
    sub.add_argument('--no-arr', action='store_true', help="don't print array fields")
    sub.add_argument('--no-str', action='store_true', help="don't print string fields")
    sub.add_argument('-l', '--truncate-length', type=int, default=TRUNCATE_LENGTH)
    sub.add_argument('-f', '--full-length', action='store_true')
    sub.add_argument('--flow-style', action='store_true')
    add_spin_time(sub)

    sub = verbs.add_parser('hz', help='Print the average publishing rate to screen')
    sub.set_defaults(handler=topic_hz)
    sub.add_argument('topic_name')
    sub.add_argument('-w', '--window', type=int, default=HZ_WINDOW)
    add_spin_time(sub)

    sub = verbs.add_parser('pub', help='Publish a message to a topic')
    sub.set_defaults(handler=topic_pub)
    sub.add_argument('topic_name')
    sub.add_argument('message_type')
    sub.add_argument('values', nargs='?', default='{}', help='message fields in YAML')
    sub.add_argument('-r', '--rate', type=float, default=1.0, metavar='N')
    sub.add_argument('-p', '--print', type=int, default=1, metavar='N')
    group = sub.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true')
    group.add_argument('-t', '--times', type=int, default=0)
    sub.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None)
    sub.add_argument('--keep-alive', type=float, default=0.1, metavar='S')
    sub.add_argument('-n', '--node-name', default=None)
    return parser


def topic(argv: Sequence[str]) -> int:
    """Dispatch ``ros2 topic ...``."""
    args = topic_parser().parse_args(argv)
    return args.handler(args)
