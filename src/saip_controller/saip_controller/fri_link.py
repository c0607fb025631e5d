"""The controller node as the remote side of FRI 1.0 (``link:=fri_udp``, `saip_controller.link`).

What the node needs beyond its DDS cycle: the endpoint (`lwr_fri.endpoint`) with its
parameters, and the observers' topics the DDS loop has from lwr_sim or lwr_fri:
``joint_states`` (the measurement, its velocity differentiated by `lwr_fri.remote`) and
``/lwr_sim/link_status`` (`lwr_fri.link_status`).
"""

from __future__ import annotations

from collections import deque

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from lwr_description import BASE_FRAME, JOINT_NAMES
from lwr_fri.endpoint import FriEndpoint, Received
from lwr_fri.link_status import datagram_status, link_status_msg
from lwr_fri.parameters import ENDPOINT_SCHEMA, FriEndpointParameters
from lwr_fri.remote import Measurement
from saip_common.cdr import JointStateEncoder, JointStateView
from saip_common.hot_loop import PUBLISH_QOS
from saip_common.ros import ParameterBinding
from saip_common.stamps import NS_PER_S
from saip_msgs.msg import LinkStatus

# Observers' copies of measurements published per cycle at most, after the answer: one a cycle
# as a rule; after a stall, whose whole backlog the endpoint judges at once, the superseded
# measurements go out over the next cycles (4 more a cycle) instead of delaying them. All of
# them in stamp order, none dropped. (All at once, the ~350 copies of a 0.35 s stall held the
# next cycles: COMMAND came back 0.6-1.6 s after the resume; 5 a cycle: 0.2 s, docs/performance.md.)
COPIES_PER_CYCLE = 5


class FriRemoteLink:
    """The node's FRI endpoint and its observers' publishers."""

    names = JOINT_NAMES  # the datagram's axis order, A1..A7

    def __init__(self, node: Node) -> None:
        self._params = ParameterBinding(node, ENDPOINT_SCHEMA)
        p: FriEndpointParameters = self._params.current
        self.endpoint = FriEndpoint(p.listen_host, p.listen_port, p.krc_host, p.krc_port,
                                    node.get_logger())
        self._pub_state = node.create_publisher(JointState, "joint_states", PUBLISH_QOS)
        self._pub_status = node.create_publisher(LinkStatus, "/lwr_sim/link_status",
                                                 PUBLISH_QOS)
        self._encoder = JointStateEncoder(JOINT_NAMES, BASE_FRAME)
        self._accepted = 0
        self._unanswered = 0  # measurements with a velocity the controller refused
        self._copies: deque[Measurement] = deque()  # measured, not yet published, in order

    def accept(self, got: Received) -> bool:
        """Whether to step this measurement: not a session's first (it has no velocity)."""
        if got.measurement.qd is None:
            return False
        self._accepted += 1
        return True

    def refused(self) -> None:
        """The controller refused the measurement: no answer went out."""
        self._unanswered += 1

    def publish(self, got: Received, msg: JointStateView) -> None:
        """The observers' copies: ``got``'s measurement (``msg``) after the ones it superseded
        (unanswered, but measured: a bag misses none), at most `COPIES_PER_CYCLE` a cycle;
        and the link status when due."""
        self._copies.extend(got.superseded)
        self._copies.append(got.measurement)
        for _ in range(min(COPIES_PER_CYCLE, len(self._copies))):
            m = self._copies.popleft()
            sec, nanosec = divmod(m.stamp_ns, NS_PER_S)
            self._pub_state.publish(self._encoder.encode(sec, nanosec, m.q, m.qd, m.tau_msr))
        if self._accepted % self._params.current.status_decimation == 0:
            e = self.endpoint
            self._pub_status.publish(link_status_msg(
                got.measurement, msg.sec, msg.nanosec, e.turnaround(),
                {"cycles": e.remote.counts["accepted"], "answered": e.answered,
                 "faults": e.faults}))

    def diagnostic_status(self, node_name: str) -> DiagnosticStatus:
        """The datagram counters for the node's /diagnostics."""
        return datagram_status(f"{node_name}: FRI datagrams", self.endpoint,
                               {"unanswered": self._unanswered})
