"""What the remote side of FRI 1.0 reports: ``/lwr_sim/link_status`` from a measurement, and
its datagram counters as a ``/diagnostics`` status.

Shared by the two remote sides (`lwr_fri.endpoint`): the KRC's own view (mode, quality,
rates, its latency mean and jitter) from the datagram, the answers' counts and turnaround from
the remote side, so that observers read one message whichever side answers.
"""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from lwr_description import BASE_FRAME
from lwr_fri.endpoint import FriEndpoint, Turnaround
from lwr_fri.remote import Measurement
from saip_common.fri_protocol import FriState
from saip_msgs.msg import LinkStatus

COUNTS = ("cycles", "answered", "consecutive_misses", "late", "duplicates", "unknown_stamps",
          "rejected", "faults")  # the remote side's counters in the message; absent ones are 0


def link_status_msg(m: Measurement, sec: int, nanosec: int, turnaround: Turnaround,
                    counts: Mapping[str, int]) -> LinkStatus:
    """The status stamped (sec, nanosec): the KRC's fields of ``m``, the remote side's
    ``counts`` (`COUNTS`) and ``turnaround`` [s] as latency percentiles."""
    msg = LinkStatus(
        mode=LinkStatus.MODE_COMMAND if m.state is FriState.COMMAND else LinkStatus.MODE_MONITOR,
        quality=int(m.quality), braking=m.braking,
        reason="none" if m.state is FriState.COMMAND else "krc_monitor",
        total_misses=m.miss_counter, answer_rate=m.answer_rate, miss_rate=m.miss_rate,
        latency_mean=m.latency, latency_p50=turnaround.p50, latency_p99=turnaround.p99,
        latency_max=turnaround.max, jitter=m.jitter,
        **{name: counts.get(name, 0) for name in COUNTS})
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = BASE_FRAME
    return msg


def datagram_status(name: str, endpoint: FriEndpoint, counts: Mapping[str, int]
                    ) -> DiagnosticStatus:
    """The endpoint's counters (datagrams by verdict, answers, superseded, faults) and the
    caller's ``counts``; WARN once any datagram was refused."""
    remote = endpoint.remote.counts
    values = {**remote, **counts, "answered": endpoint.answered,
              "superseded": endpoint.superseded, "faults": endpoint.faults}
    refused = sum(v for k, v in remote.items()
                  if k not in ("accepted", "sessions", "lost", "resynced"))
    status = DiagnosticStatus(
        name=name, level=DiagnosticStatus.WARN if refused else DiagnosticStatus.OK,
        message=f"{refused} refused" if refused else "ok", hardware_id="KRC")
    status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(values.items())]
    return status
