"""Drive the running system over DDS only: topics, parameter services, simulator services.

The demo, the experiments and the end-to-end tests talk to the real nodes exactly as a user
would with ``ros2 topic pub``, ``ros2 param set`` and ``ros2 service call``: through a client
node in its own rclpy context whose executor spins in a background thread, so calls block the
caller, never the callbacks. Nothing here knows the controller's internals.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Self

import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import SetParametersResult
from rclpy.client import Client
from rclpy.context import Context
from rclpy.duration import Duration as RclpyDuration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_srvs.srv import SetBool, Trigger

from lwr_description import BASE_FRAME
from saip_common.cdr import header_stamp_ns
from saip_common.hot_loop import HotSubscription
from saip_experiments.processes import DEFAULT_TIMEOUT_S, RosProcess, WaitTimeoutError, wait_until
from saip_msgs.srv import ApplyPush, SetPhantomPose

COLLECT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
NEWEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)  # `Newest`: no backlog
# A collector's queue is taken empty this often at the latest: at 1.3 kHz the 1000 messages
# of COLLECT_QOS last 0.77 s, so a drain thread starved for 0.7 s still loses none. Reads take
# it empty themselves: the period costs no reader latency, only wake-ups (20 a second) of a
# thread that may run on a CPU of the live loop (`make bench`'s runner).
DRAIN_PERIOD_S = 0.05
# Service answers are polled this often: a stepped lockstep run makes one call per cycle.
SERVICE_POLL_S = 0.001


class HarnessCallError(RuntimeError):
    """A service or parameter call failed; the message says which and why."""


class Collector:
    """Every message of one topic, in arrival order: taken as bytes, deserialized once each
    when first read.

    Why not an executor callback per message: beside a lockstep system running flat out
    (1.3 kHz, four collected topics), that cost the test process 0.84 of a CPU of the two the
    system runs on, more than the simulator or the controller took (docs/performance.md). The
    client's drain thread (`SystemClient`) and every read take the queue empty instead, and
    most collected messages are only counted, or only the newest is read.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self._msg_type = msg_type
        self._sub: HotSubscription | None = HotSubscription(node, msg_type, topic, qos, raw=True)
        self._raw: list[bytes] = []
        self._messages: list[Any] = []  # the first len(_messages) of _raw, deserialized
        self._lock = threading.Lock()  # _raw, and the order of what is taken into it
        self._decode_lock = threading.Lock()  # _messages

    def drain(self) -> None:
        """Take every queued message (none once the client closed: what came stays readable)."""
        with self._lock:
            while self._sub is not None and (raw := self._sub.take(0.0)) is not None:
                self._raw.append(raw)

    def snapshot(self) -> list[Any]:
        """A copy of what arrived so far."""
        self.drain()
        with self._decode_lock:
            with self._lock:
                pending = self._raw[len(self._messages):]
            self._messages.extend(deserialize_message(raw, self._msg_type) for raw in pending)
            return list(self._messages)

    def __len__(self) -> int:
        self.drain()
        with self._lock:
            return len(self._raw)

    def newest_stamp_ns(self) -> int:
        """The header stamp [ns] of the last message (0 before the first), from its bytes."""
        self.drain()
        with self._lock:
            return header_stamp_ns(self._raw[-1]) if self._raw else 0

    def destroy(self) -> None:
        """Release the subscription's wait set (the node destroys the subscription)."""
        with self._lock:
            if self._sub is not None:
                self._sub.destroy()
                self._sub = None


class Newest:
    """The newest message of a topic, taken when asked, never handed to an executor callback.

    Why: a lockstep run publishes its per-cycle topics at several hundred Hz, and with a
    `Collector`'s executor callback per message the runner's executor thread took 230-300 µs
    of CPU per millisecond, beside a loop that has two CPUs (docs/performance.md). Offers a
    `Collector`'s reading side: ``len`` counts the messages taken (a burst between two reads
    counts once), ``snapshot`` holds the newest one.
    """

    def __init__(self, node: Node, msg_type: type, topic: str) -> None:
        self._msg_type = msg_type
        self._sub = HotSubscription(node, msg_type, topic, NEWEST_QOS, raw=True)
        self._raw: bytes | None = None
        self._msg: Any = None
        self._taken = 0
        self._lock = threading.Lock()

    def _take(self) -> None:
        with self._lock:
            while (raw := self._sub.take(0.0)) is not None:
                self._raw, self._msg = raw, None
                self._taken += 1

    def snapshot(self) -> list[Any]:
        """The newest message, deserialized ([] before the first)."""
        self._take()
        with self._lock:
            if self._raw is not None and self._msg is None:
                self._msg = deserialize_message(self._raw, self._msg_type)
            return [] if self._msg is None else [self._msg]

    def __len__(self) -> int:
        self._take()
        with self._lock:
            return self._taken

    def newest_stamp_ns(self) -> int:
        """The header stamp [ns] of the newest message (0 before the first), read from its
        bytes: the runner asks at every 1 ms poll, and a whole deserialization is ~30 µs."""
        self._take()
        with self._lock:
            return 0 if self._raw is None else header_stamp_ns(self._raw)

    def destroy(self) -> None:
        """Release the subscription's wait set (the node destroys the subscription)."""
        self._sub.destroy()


class SystemClient:
    """A client node for the running system; use as a context manager."""

    def __init__(self, name: str = "saip_harness", use_sim_time: bool = False) -> None:
        self._context = Context()
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        # use_sim_time: the setpoints it stamps are on the run's clock (the simulator's /clock)
        self.node = Node(name, context=self._context, start_parameter_services=False,
                         parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)])
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"{name}_spin", daemon=True)
        self._thread.start()
        self._publishers: dict[str, Any] = {}
        self._param_clients: dict[str, AsyncParameterClient] = {}
        self._clients: dict[tuple[type, str], Client] = {}
        self._newest: list[Newest] = []
        self._collectors: list[Collector] = []
        self._drainer = threading.Thread(target=self._drain, name=f"{name}_drain", daemon=True)
        self._drainer.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _drain(self) -> None:
        """Take the collectors' queues empty every DRAIN_PERIOD_S, read or not: a queue
        holds a collected topic's last 1000 messages only."""
        while not self._stop.wait(DRAIN_PERIOD_S):
            for collector in list(self._collectors):
                collector.drain()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down."""
        self._stop.set()
        # A starved spin thread (beside SCHED_FIFO nodes) may take long to see the flag; its
        # node must not be destroyed under it.
        self._thread.join(timeout=60.0)
        self._drainer.join(timeout=60.0)
        self._executor.shutdown()
        for reader in (*self._newest, *self._collectors):
            reader.destroy()
        self.node.destroy_node()
        self._context.try_shutdown()

    # --- topics ----------------------------------------------------------------------------

    def collect(self, msg_type: type, topic: str, qos: QoSProfile = COLLECT_QOS) -> Collector:
        """Start collecting every message of a topic."""
        collector = Collector(self.node, msg_type, topic, qos)
        self._collectors.append(collector)
        return collector

    def newest(self, msg_type: type, topic: str) -> Newest:
        """Start keeping the newest message of a topic (`Newest`)."""
        newest = Newest(self.node, msg_type, topic)
        self._newest.append(newest)
        return newest

    def publish(self, msg_type: type, topic: str, msg: Any, delivered: bool = False) -> None:
        """Publish one message (reliable, depth 10, like ``ros2 topic pub --once``); with
        ``delivered``, return once every subscriber acknowledged it (under load a message can
        take longer than any fixed wait).

        A new publisher's first message is always waited for: discovery is asymmetric, so the
        writer can see the reader before the reader has matched the writer, and a sample sent
        then is dropped and only repaired at the writer's next heartbeat, seconds later (the
        likely cause of a clean-clone CI failure in which a test's first pose setpoint never
        moved the arm within its 2 simulated seconds; the logs cannot tell)."""
        pub = self._publishers.get(topic)
        first = pub is None
        if pub is None:
            pub = self.node.create_publisher(msg_type, topic, 10)
            self._publishers[topic] = pub
            wait_until(lambda: pub.get_subscription_count() > 0, f"a subscriber on {topic}")
        pub.publish(msg)
        if ((delivered or first)
                and not pub.wait_for_all_acked(RclpyDuration(seconds=DEFAULT_TIMEOUT_S))):
            raise HarnessCallError(f"{topic}: not acknowledged within {DEFAULT_TIMEOUT_S} s")

    def send_pose(
        self, xyz: Sequence[float], quat_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
        topic: str = "/saip_controller/target_pose", frame: str = BASE_FRAME,
        delivered: bool = False,
    ) -> None:
        """Send a pose setpoint [m] in the base frame (``delivered``: see `publish`)."""
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp = self.node.get_clock().now().to_msg()
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = (float(v) for v in xyz)
        o.x, o.y, o.z, o.w = (float(v) for v in quat_xyzw)
        self.publish(PoseStamped, topic, msg, delivered)

    def first_message(self, msg_type: type, topic: str,
                      timeout_s: float = DEFAULT_TIMEOUT_S) -> Any:
        """The first message of a topic; its reader is gone afterwards (at 1 kHz every reader
        costs the writer a delivery per message). Taken from a `HotSubscription`, which no
        executor waits on: a subscription destroyed under the spinning executor raised
        InvalidHandle in its thread."""
        hot = HotSubscription(self.node, msg_type, topic, NEWEST_QOS)
        try:
            deadline = time.monotonic() + timeout_s
            while (msg := hot.take(0.1)) is None:
                if time.monotonic() > deadline:
                    raise WaitTimeoutError(f"no message on {topic} within {timeout_s} s")
            return msg
        finally:
            hot.destroy()
            self.node.destroy_subscription(hot.subscription)

    def wait_for_messages(
        self, collector: Collector, count: int, timeout_s: float = DEFAULT_TIMEOUT_S
    ) -> list[Any]:
        """Wait until a collector holds at least count messages; return them."""
        wait_until(lambda: len(collector) >= count, f"{count} messages", timeout_s)
        return collector.snapshot()

    def wait_for_subscription(self, topic: str, node_name: str,
                              timeout_s: float = DEFAULT_TIMEOUT_S,
                              process: RosProcess | None = None,
                              stale: frozenset[bytes] = frozenset()) -> None:
        """Until the graph shows ``node_name``'s subscription to ``topic`` (a graph event,
        not a log line of the node's); with ``process``, fail as soon as that one exits.
        ``stale``: endpoints not to count (`subscriptions_of`), e.g. those of a killed node of
        the same name, which stay in the graph until its participant's lease runs out."""
        self._wait_for_endpoint(self.node.get_subscriptions_info_by_topic, topic, node_name,
                                "subscribed to", timeout_s, process, stale)

    def wait_for_publisher(self, topic: str, node_name: str,
                           timeout_s: float = DEFAULT_TIMEOUT_S,
                           process: RosProcess | None = None) -> None:
        """Until the graph shows ``node_name``'s publisher of ``topic`` (as
        `wait_for_subscription`)."""
        self._wait_for_endpoint(self.node.get_publishers_info_by_topic, topic, node_name,
                                "publishing", timeout_s, process, frozenset())

    def subscriptions_of(self, topic: str, node_name: str) -> frozenset[bytes]:
        """The endpoint ids of ``node_name``'s subscriptions to ``topic`` in the graph now."""
        return frozenset(bytes(info.endpoint_gid)
                         for info in self.node.get_subscriptions_info_by_topic(topic)
                         if info.node_name == node_name)

    @staticmethod
    def _wait_for_endpoint(endpoints: Callable[[str], list[Any]], topic: str, node_name: str,
                           what: str, timeout_s: float, process: RosProcess | None,
                           stale: frozenset[bytes]) -> None:
        def seen() -> bool:
            if any(info.node_name == node_name and bytes(info.endpoint_gid) not in stale
                   for info in endpoints(topic)):
                return True
            if process is not None and not process.running():
                raise WaitTimeoutError(f"{process.name} exited ({process.popen.returncode}) "
                                       f"before {what} {topic}:\n{process.output()}")
            return False

        wait_until(seen, f"{node_name} {what} {topic}", timeout_s)

    # --- parameters ------------------------------------------------------------------------

    def _param_client(self, node: str) -> AsyncParameterClient:
        client = self._param_clients.get(node)
        if client is None:
            client = AsyncParameterClient(self.node, node)
            if not client.wait_for_services(timeout_sec=DEFAULT_TIMEOUT_S):
                raise HarnessCallError(f"parameter services of {node} not found")
            self._param_clients[node] = client
        return client

    def set_parameters(self, node: str, **values: Any) -> list[SetParametersResult]:
        """Set parameters through the standard service (what ``ros2 param set`` calls)."""
        client = self._param_client(node)
        params = [Parameter(name, value=value) for name, value in values.items()]
        response = self._wait(client.set_parameters(params), f"set_parameters on {node}")
        return list(response.results)

    def get_parameter(self, node: str, name: str) -> Any:
        """One parameter's value through the standard service."""
        response = self._wait(self._param_client(node).get_parameters([name]),
                              f"get_parameters on {node}")
        return Parameter.from_parameter_msg(ParameterMsg(name=name, value=response.values[0])).value

    # --- services --------------------------------------------------------------------------

    def prepare(self, srv_type: type, service: str, timeout_s: float = DEFAULT_TIMEOUT_S,
                process: RosProcess | None = None) -> Client:
        """The kept client of a service, created and waited for if new. Creating it early
        gives DDS time to match its response reader too: a server that answers before that
        loses the response (rmw_fastrtps "failed to send response"), while the request was
        served. With ``process`` (the server's), fail as soon as that one exits."""
        client = self._clients.get((srv_type, service))
        if client is None:
            client = self.node.create_client(srv_type, service)

            def ready() -> bool:
                if client.service_is_ready():
                    return True
                if process is not None and not process.running():
                    raise HarnessCallError(f"{process.name} exited ({process.popen.returncode})"
                                           f" before offering {service}:\n{process.output()}")
                return False

            try:
                wait_until(ready, f"service {service}", timeout_s)
            except WaitTimeoutError:
                self.node.destroy_client(client)
                raise HarnessCallError(f"service {service} not available") from None
            except HarnessCallError:
                self.node.destroy_client(client)
                raise
            self._clients[(srv_type, service)] = client
        return client

    def call(self, srv_type: type, service: str, request: Any,
             timeout_s: float = DEFAULT_TIMEOUT_S) -> Any:
        """Call a service and wait for its response (one client per service, kept)."""
        client = self.prepare(srv_type, service, timeout_s)
        return self._wait(client.call_async(request), service, timeout_s)

    def sim(self, service: str, data: bool | None = None) -> Any:
        """Call one of lwr_sim's Trigger/SetBool services (reset, step; pause with data)."""
        if data is None:
            return self._checked(self.call(Trigger, f"/lwr_sim/{service}", Trigger.Request()))
        return self._checked(
            self.call(SetBool, f"/lwr_sim/{service}", SetBool.Request(data=data))
        )

    def move_phantom(self, xyz: Sequence[float]) -> None:
        """Move the phantom's anchor [m] in the base frame."""
        req = SetPhantomPose.Request()
        req.position.x, req.position.y, req.position.z = (float(v) for v in xyz)
        self._checked(self.call(SetPhantomPose, "/lwr_sim/set_phantom_pose", req))

    def push(self, link: str, force: Sequence[float], duration_s: float) -> None:
        """Push a link with a force [N] in the base frame for a while (a human's push)."""
        req = ApplyPush.Request(link=link, duration=float(duration_s))
        f = req.wrench.force
        f.x, f.y, f.z = (float(v) for v in force)
        self._checked(self.call(ApplyPush, "/lwr_sim/apply_push", req))

    @staticmethod
    def _checked(response: Any) -> Any:
        if not response.success:
            raise HarnessCallError(response.message)
        return response

    def _wait(self, future: Future, what: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> Any:
        try:
            wait_until(future.done, what, timeout_s, poll_s=SERVICE_POLL_S)
        except WaitTimeoutError:
            future.cancel()
            raise
        return future.result()


def sleep_sim(collector: Collector, seconds: float, period_s: float = 0.001) -> None:
    """Wait until a 1 kHz topic has delivered ``seconds`` of simulated time more."""
    start = len(collector)
    wait_until(lambda: len(collector) - start >= round(seconds / period_s),
               f"{seconds} s of simulated time", max(DEFAULT_TIMEOUT_S, 20 * seconds))
