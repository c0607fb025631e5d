"""The ``lwr_fri`` node: the remote side of FRI 1.0 for the KUKA LWR 4+, between a KRC (real,
or lwr_sim with ``link:=fri_udp``) and ROS.

One cycle, in the main thread (the hot path of `saip_common.hot_loop`, as lwr_sim's and the
controller's):

1. wait for a measurement datagram on ``listen_host:listen_port``; take whatever else is
   queued too and judge every one (`lwr_fri.endpoint`): only the newest valid one is
   answered, the others count as superseded. Refused datagrams are counted by reason and
   logged (throttled);
2. publish it on ``joint_states`` (raw CDR) with its stamp, after the superseded ones, and
   every ``status_decimation`` measurements ``/lwr_sim/link_status`` from its interface fields;
3. take ``torque_command`` until the one carrying this stamp arrives, at most
   ``answer_timeout`` (0: the KRC's cycle); answer with one ``tFriCmdData`` (joint impedance,
   zero stiffness, ``addJntTrq`` = the efforts) to the address the measurement came from.
   No valid answer in time: nothing is sent, and the KRC bridges or stops, as it would for a
   lost packet. A command that is not finite or names other joints is never forwarded.

The datagram counters go to ``/diagnostics`` every ``diagnostics_period``.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from lwr_description import BASE_FRAME, JOINT_NAMES
from lwr_fri.endpoint import FriEndpoint, Received
from lwr_fri.link_status import datagram_status, link_status_msg
from lwr_fri.parameters import SCHEMA, FriParameters
from lwr_fri.remote import Measurement
from saip_common.cdr import CdrError, JointStateEncoder, TorqueCommandDecoder
from saip_common.hot_loop import (
    CYCLE_QOS,
    PUBLISH_QOS,
    SETPOINT_QOS,
    GcPacer,
    HotSubscription,
    run_cycle_node,
)
from saip_common.joint_order import JointNamesError, JointOrder
from saip_common.ros import ParameterBinding
from saip_common.stamps import NS_PER_S, stamp_ns
from saip_common.values import all_finite
from saip_msgs.msg import LinkStatus, TorqueCommand

NODE_NAME = "lwr_fri"
WAIT_STEP_S = 0.1  # longest blocking wait before looking at the stop flag


class LwrFriNode(Node):
    """Publishes the KRC's measurements as joint states and answers them with torques."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self._params = ParameterBinding(self, SCHEMA)
        p: FriParameters = self._params.current
        self._endpoint = FriEndpoint(p.listen_host, p.listen_port, p.krc_host, p.krc_port,
                                     self.get_logger())
        # After the bind: the harness takes this publisher in the graph as "listening".
        self._pub_state = self.create_publisher(JointState, "joint_states", PUBLISH_QOS)
        self._pub_status = self.create_publisher(LinkStatus, "/lwr_sim/link_status",
                                                 PUBLISH_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", SETPOINT_QOS)
        self._commands = HotSubscription(self, TorqueCommand, "torque_command", CYCLE_QOS,
                                         raw=True)
        self._encoder = JointStateEncoder(JOINT_NAMES, BASE_FRAME)
        self._decoder = TorqueCommandDecoder(JOINT_NAMES)
        self._order = JointOrder(JOINT_NAMES)
        self._answers = dict.fromkeys(("unanswered", "consecutive_unanswered", "late",
                                       "duplicates", "unknown_stamps", "rejected"), 0)
        self._answered_stamp = -1
        self._stop = False

    def stop(self) -> None:
        """Make the cycle loop return (from another thread)."""
        self._stop = True

    def destroy_node(self) -> None:
        """Close the socket, release the hot subscription's wait set, then the node."""
        self._endpoint.close()
        self._commands.destroy()
        super().destroy_node()

    # --- the cycle -------------------------------------------------------------------------

    def run(self) -> None:
        """The cycle loop, until `stop` or shutdown; call from the main thread."""
        gc_pacer = GcPacer()
        next_diagnostics = time.monotonic()
        accepted = 0
        try:
            while not self._stop and self.context.ok():
                got = self._endpoint.receive(WAIT_STEP_S)
                if got is not None and got.measurement.qd is not None:
                    accepted += 1
                    self._cycle(got, accepted)
                elif got is not None:  # a new session's first: no answer, but its backlog
                    self._publish_backlog(got)
                if time.monotonic() >= next_diagnostics:
                    self._publish_diagnostics()
                    next_diagnostics = time.monotonic() + self._params.current.diagnostics_period
                gc_pacer.cycle_done()
        finally:
            gc_pacer.stop()

    def _cycle(self, got: Received, accepted: int) -> None:
        self._publish_backlog(got)
        m = got.measurement
        sec, nanosec = self._publish_state(m)
        p = self._params.current
        tau = self._answer_for(m.stamp_ns, got.received + (p.answer_timeout
                                                           or m.cmd_sample_time))
        a = self._answers
        if tau is None:
            a["unanswered"] += 1
            a["consecutive_unanswered"] += 1
        else:
            self._endpoint.answer(got, tau)
            a["consecutive_unanswered"] = 0
        if accepted % p.status_decimation == 0:
            e = self._endpoint
            self._pub_status.publish(link_status_msg(
                m, sec, nanosec, e.turnaround(),
                {**a, "cycles": e.remote.counts["accepted"], "answered": e.answered,
                 "consecutive_misses": a["consecutive_unanswered"], "faults": e.faults}))

    def _publish_backlog(self, got: Received) -> None:
        """The measurements ``got`` superseded, in stamp order, before ``got`` itself: observers
        (a bag) get every one and the controller's stamps stay in order (it answers the
        newest it takes). Each costs a publish (about 45 µs) of the newest's answer time: a
        backlog of tens, after a stall of the node, leaves that answer late too."""
        for older in got.superseded:
            self._publish_state(older)

    def _publish_state(self, m: Measurement) -> tuple[int, int]:
        """``m`` on ``joint_states``; its stamp (s, ns)."""
        sec, nanosec = divmod(m.stamp_ns, NS_PER_S)
        self._pub_state.publish(self._encoder.encode(sec, nanosec, m.q, m.qd, m.tau_msr))
        return sec, nanosec

    def _answer_for(self, wanted_ns: int, deadline: float) -> np.ndarray | None:
        """The efforts of the torque_command stamped ``wanted_ns``, taken until ``deadline``
        (monotonic); None if none valid came."""
        a = self._answers
        while True:
            raw = self._commands.take(min(deadline - time.monotonic(), WAIT_STEP_S))
            if raw is None:
                if time.monotonic() >= deadline or self._stop or not self.context.ok():
                    return None
                continue
            try:
                msg = self._decoder.decode(raw)
            except CdrError as exc:
                self._reject(f"not a TorqueCommand: {exc}")
                continue
            stamp = stamp_ns(msg)
            if stamp == self._answered_stamp:
                a["duplicates"] += 1
            elif stamp < wanted_ns:
                a["late"] += 1  # it answers a measurement already given up on
            elif stamp > wanted_ns:
                a["unknown_stamps"] += 1
            else:
                try:
                    tau = self._order.values(msg.name, msg.effort)
                except JointNamesError as exc:
                    self._reject(str(exc))
                    continue
                if not all_finite(tau):
                    self._reject("not finite")
                    continue
                self._answered_stamp = stamp
                return tau

    def _reject(self, reason: str) -> None:
        self._answers["rejected"] += 1
        self.get_logger().warning(f"torque command rejected ({reason}); not sent to the KRC",
                                  throttle_duration_sec=1.0)

    # --- observers -------------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[datagram_status(f"{NODE_NAME}: FRI datagrams",
                                                      self._endpoint, self._answers)])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(msg)


def _finish(node: LwrFriNode) -> None:
    node.stop()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run lwr_fri lwr_fri``."""
    run_cycle_node(LwrFriNode, NODE_NAME, args, before_destroy=_finish)
