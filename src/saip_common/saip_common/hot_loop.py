"""The 1 kHz hot path of both nodes: one subscription taken directly, no executor in the way.

Why (measured, docs/performance.md): an rclpy executor spends ~100-200 µs of Python per
callback rebuilding its wait set, and a second thread that paces the cycle must win the GIL
back from it. So the cycle thread takes its one per-cycle message itself, from a wait set that
holds only that subscription (what ``rclpy.wait_for_message`` does, kept for the whole run),
while services, parameters and setpoints stay on an ordinary executor in a background thread
that is idle almost always. The subscription belongs to a callback group no executor runs.

`tune_process` holds the process-wide settings of the hot path (GC, GIL switch interval);
`start_realtime` the node's real-time parameters (`saip_common.realtime`); `run_cycle_node` is
the entry point of both nodes.
"""

from __future__ import annotations

import dataclasses
import faulthandler
import gc
import sys
import threading
import traceback
from collections.abc import Callable
from contextlib import suppress
from typing import Any, Protocol, TypeVar

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription

from saip_common.realtime import SCHEMA as REALTIME_SCHEMA
from saip_common.realtime import apply_realtime, step_down_priority
from saip_common.ros import ParameterBinding
from saip_common.schema import ParameterError

# The GIL is handed to a waiting thread after this long (CPython's default: 5 ms, five cycles).
SWITCH_INTERVAL_S = 0.0002
# The two ends of the 1 kHz cycle (lwr_sim and saip_controller) read with CYCLE_QOS: one
# state in and one command out per cycle, only the newest matters, never a backlog.
CYCLE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
# Their publishers keep a second of history, so a reliable reader that stalls (the recorder,
# up to 0.2 s in the 10-minute soak) still gets every message; the depth-1 cycle readers
# still take only the newest. (Depth 100 lost ~0.2 % of the states in that soak.)
PUBLISH_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Setpoints (their publishers and the controller's subscriptions) and /diagnostics: a few a
# second at most, each one kept until taken.
SETPOINT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# Young generations are collected between cycles, never inside one (see `GcPacer`).
GC_YOUNG_EVERY_CYCLES = 1000
GC_FULL_EVERY_CYCLES = 60_000


class NotExecuted(CallbackGroup):
    """A callback group no executor runs: its entities are served by the cycle thread."""

    def can_execute(self, entity: object) -> bool:
        """Never: the executor leaves the entity out of its wait set."""
        return False

    def beginning_execution(self, entity: object) -> bool:
        """Never."""
        return False

    def ending_execution(self, entity: object) -> None:
        """Nothing began."""


def _unused(_msg: object) -> None:
    """The callback rclpy requires; never called (the group is never executed)."""


class HotSubscription:
    """One subscription whose messages the cycle thread takes itself (wait set + take).

    With ``raw`` it hands out the serialized CDR bytes (`saip_common.cdr` decodes the loop's
    messages in a few µs, where rclpy's conversion to a message object costs tens).
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile,
                 raw: bool = False) -> None:
        self._msg_type = msg_type
        self._raw = raw
        self._sub = node.create_subscription(msg_type, topic, _unused, qos,
                                             callback_group=NotExecuted())
        self._handle = self._sub.handle
        self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, node.context.handle)
        self._sigint = SignalHandlerGuardCondition(node.context)  # Ctrl-C wakes the wait

    def take(self, timeout_s: float) -> Any | None:
        """The oldest queued message (its bytes if raw), waiting up to timeout_s [s] for one;
        None if none came."""
        msg_info = self._handle.take_message(self._msg_type, self._raw)
        if msg_info is None and timeout_s > 0.0:
            ws = self._wait_set
            ws.clear_entities()
            ws.add_subscription(self._handle)
            ws.add_guard_condition(self._sigint.handle)
            ws.wait(round(timeout_s * 1e9))
            msg_info = self._handle.take_message(self._msg_type, self._raw)
        return None if msg_info is None else msg_info[0]

    @property
    def subscription(self) -> Subscription:
        """The rclpy subscription, for a caller that destroys it before its node."""
        return self._sub

    def destroy(self) -> None:
        """Release the guard condition (the node destroys the subscription)."""
        self._sigint.destroy()


class BackgroundExecutor:
    """A SingleThreadedExecutor spinning one node in a daemon thread (services, parameters,
    setpoints), one SCHED_FIFO priority below the cycle (`realtime.step_down_priority`).

    Why below: at the cycle's own priority on the cycle's CPU, a callback (a setpoint: 0.4 ms of
    Python with the executor's wait set, 1.3 ms when they come 100 ms apart) ran to its end
    before the cycle thread, or the DDS thread that wakes it, could run: in `make bench` most
    late answers came every 100 ms, at the rate of its setpoints (docs/performance.md). Below
    it, the cycle preempts the callback at once and then waits for the GIL about a switch
    interval (`SWITCH_INTERVAL_S`).

    It waits without a timeout (an idle executor woke ten times a second to rebuild its wait
    set, under the GIL); a guard condition of the node wakes it to stop (a wake-up of the
    executor itself does not end ``spin_once``, and ``spin_once_until_future_complete`` adds a
    callback to its future at every call). Only once its thread has ended is
    ``executor.shutdown()`` called: rclpy's shutdown destroys the executor's guard conditions
    at once, and a thread still waiting on them then crashed the node at exit (SIGSEGV in 4 of
    25 SIGINT stops, seen in CI).
    """

    def __init__(self, node: Node) -> None:
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self._stop = threading.Event()
        self._wake = node.create_guard_condition(_woken)
        self._logger = node.get_logger()
        self._thread = threading.Thread(target=self._spin, name=f"{node.get_name()}_executor",
                                        daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        priority = step_down_priority()
        if priority:
            self._logger.info(f"executor: SCHED_FIFO {priority}")
        with suppress(ExternalShutdownException):
            while not self._stop.is_set():
                self.executor.spin_once()

    def shutdown(self) -> None:
        """Stop spinning, wait for the thread, then release the executor."""
        self._stop.set()
        self._wake.trigger()
        self._thread.join()
        self.executor.shutdown()


def _woken() -> None:
    """The stop guard condition's callback: returning from it ends the executor's wait."""


class GcPacer:
    """Automatic GC off; the cycle thread collects at its own pace, between cycles.

    After start-up everything long-lived is frozen out of the collector's sight
    (``gc.freeze``), so a pass costs a few µs to a few ms (full) and is never triggered
    in the middle of a cycle by an allocation count; cyclic garbage still goes, within a minute.
    """

    def __init__(self) -> None:
        gc.collect()
        gc.freeze()
        gc.disable()
        self._count = 0

    def cycle_done(self) -> None:
        """Call once per cycle, where a few µs do not delay anything."""
        self._count += 1
        if self._count % GC_YOUNG_EVERY_CYCLES == 0:
            gc.collect(2 if self._count % GC_FULL_EVERY_CYCLES == 0 else 1)

    @staticmethod
    def stop() -> None:
        """Back to automatic collection."""
        gc.enable()


def tune_process() -> None:
    """Hand the GIL over quickly when the idle executor thread wakes for a service call."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)


def start_realtime(node: Node, priority_waived: str | None = None) -> None:
    """Declare the node's real-time parameters and apply them to all its threads (DDS ones
    included); what the system refuses is logged once as a warning. ``priority_waived`` says
    why the node keeps the normal scheduler whatever ``thread_priority`` asks (a loop that runs
    flat out, as a lockstep simulator does, would starve every other process under FIFO)."""
    binding = ParameterBinding(node, REALTIME_SCHEMA)
    params = binding.current
    logger = node.get_logger()
    if priority_waived is not None and params.thread_priority:
        logger.info(f"thread_priority {params.thread_priority} not applied: {priority_waived}")
        params = dataclasses.replace(params, thread_priority=0)
    report = apply_realtime(params, warn=logger.warning)
    logger.info(
        f"real time: {f'SCHED_FIFO {report.priority}' if report.priority else 'normal scheduler'}"
        f", CPUs {list(report.cpus)}, {report.threads} threads, memory "
        f"{'locked' if report.memory_locked else 'not locked'}, idle wake-up latency "
        f"{'system default' if report.dma_latency_us is None else f'{report.dma_latency_us} µs'}"
    )


class CycleNode(Protocol):
    """A node whose 1 kHz cycle runs in the main thread until shutdown."""

    def run(self) -> None: ...

    def destroy_node(self) -> None: ...


N = TypeVar("N", bound=CycleNode)


def run_cycle_node(
    make_node: Callable[[], N], name: str, args: list[str] | None = None,
    before_destroy: Callable[[N], None] | None = None,
    priority_waived: Callable[[N], str | None] | None = None,
) -> None:
    """The entry point both nodes share (what ``ros2 run`` starts).

    The cycle runs in the main thread and services on a `BackgroundExecutor`; SIGINT/SIGTERM
    stop it cleanly. An invalid start-up parameter (the schema's or rclpy's range check)
    exits 2 with its reason; a cycle that fails for any other reason exits 1 with its
    traceback, never leaving a silent node.
    """
    faulthandler.enable()  # a fatal signal in a C extension prints every thread's stack
    rclpy.init(args=args)
    tune_process()
    node: N | None = None
    background: BackgroundExecutor | None = None
    code = 0
    try:
        node = make_node()
        start_realtime(node, None if priority_waived is None  # type: ignore[arg-type]
                       else priority_waived(node))
        background = BackgroundExecutor(node)  # type: ignore[arg-type]
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterValueException) as exc:
        # the schema's refusal, or rclpy's own range check of a start-up value: the reason
        rclpy.logging.get_logger(name).fatal(str(exc))
        code = 2
    except Exception:
        if rclpy.ok():  # not a shutdown (SIGINT/SIGTERM) that took the publishers away
            rclpy.logging.get_logger(name).fatal(f"cycle failed:\n{traceback.format_exc()}")
            code = 1
    finally:
        if node is not None and before_destroy is not None:
            before_destroy(node)
        if background is not None:
            background.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        raise SystemExit(code)
