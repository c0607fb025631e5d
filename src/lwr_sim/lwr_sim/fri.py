"""FRI link semantics of the KUKA KRC, without MuJoCo or ROS: modes, quality, watchdog, limits.

What is reproduced (Schreiber et al., "The Fast Research Interface for the KUKA Lightweight
Robot", ICRA 2010 workshop; public ``friComm.h``; see shared/notes/lwr4plus-and-fri.md):

- One cycle (``cycle_time``, 1 ms by default): the robot sends a state, the remote side answers
  with a torque command carrying the stamp of the state it answers. An answer that arrives
  before the next cycle boundary (``tick``), and less than one cycle after its state, is
  *in time*; otherwise the cycle is *missed*.
- Two modes: MONITOR (data only, no torque applied, arm on its brakes) and COMMAND.
- Quality UNACCEPTABLE=0 / BAD=1 / OK=2 / PERFECT=3 from the last ``quality_window`` cycles
  (FRI: last 100 packets): answer rate, mean latency and jitter (latency standard deviation),
  thresholds as fractions of the cycle time. Latencies of late answers count too, as long as
  their cycle is still in the window. Before the window has filled, the cycles not yet
  seen count as unanswered, so quality climbs from UNACCEPTABLE at start-up as on the real link.
- A missed cycle in COMMAND mode is bridged by holding the previous command (FRI extrapolates
  the previous command; for a torque command the zero-order hold is that extrapolation).
- ``max_consecutive_misses`` missed cycles, quality at or below ``quality_drop_level``, or a
  limit violation (joint speed above its URDF limit, or a joint moving further beyond its
  range) force MONITOR mode and the safe state (brakes), with a reason.
- COMMAND mode is (re-)entered only after ``command_mode_entry_cycles`` consecutive cycles of
  quality >= OK ending with an in-time answer (FRI: "adequate timing for a while").
- Commands are saturated at the axis effort limits; non-finite or wrong-length commands are
  rejected and counted (the cycle then counts as missed unless a valid answer follows).

Time is always an argument (seconds of any monotonic clock), never read here, so the same code
serves a wall-clock-paced node and a lockstep node.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from enum import Enum, IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lwr_sim.sim_parameters import SimParameters
from saip_common.fri_protocol import FriQuality as Quality  # friComm.h's FRI_QUALITY
from saip_common.percentiles import nearest_rank_sorted
from saip_common.values import all_finite


class Mode(IntEnum):
    """FRI state, numbered as ``FRI_STATE_MON`` / ``FRI_STATE_CMD`` in ``friComm.h``."""

    MONITOR = 1
    COMMAND = 2


class StopReason(Enum):
    """Why the link is in MONITOR mode (NONE while commanding)."""

    NONE = "none"
    STARTUP = "startup"
    COMMAND_TIMEOUT = "command_timeout"
    QUALITY = "quality"
    VELOCITY_LIMIT = "velocity_limit"
    POSITION_LIMIT = "position_limit"


class CommandVerdict(Enum):
    """What ``FriLink.on_command`` did with a command."""

    ACCEPTED = "accepted"
    LATE = "late"
    DUPLICATE = "duplicate"
    UNKNOWN_STAMP = "unknown_stamp"
    REJECTED = "rejected"


class FriError(ValueError):
    """Invalid use of the link (e.g. limits of the wrong size); names the offending value."""


@dataclass(frozen=True)
class JointLimits:
    """Axis limits read from the URDF: positions [rad], speeds [rad/s], torques [N*m]."""

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.names)
        for label in ("lower", "upper", "velocity", "effort"):
            values = getattr(self, label)
            if len(values) != n or not all(math.isfinite(v) for v in values):
                raise FriError(f"JointLimits.{label} = {values!r}: need {n} finite values")
        for name, lo, hi, v, e in zip(self.names, self.lower, self.upper, self.velocity,
                                      self.effort, strict=True):
            if not (lo < hi and v > 0.0 and e > 0.0):
                raise FriError(f"JointLimits of {name}: need lower < upper and positive "
                               f"velocity and effort, got {lo}, {hi}, {v}, {e}")


class CycleDecision(NamedTuple):
    """What the robot does in the cycle just closed by ``FriLink.tick`` (a named tuple: built
    every cycle, it costs a third less than a frozen dataclass).

    ``tau`` [N*m] is the torque to command (saturated; zeros while braking); the robot adds
    gravity compensation itself. ``braking``: the safe state, brakes closed, drives off.
    """

    cycle: int
    mode: Mode
    quality: Quality
    tau: NDArray[np.float64]
    braking: bool
    answered: bool
    bridged: bool
    saturated: bool
    mode_changed: bool
    reason: StopReason
    consecutive_misses: int
    total_misses: int


def reported(value: float) -> float:
    """A window statistic as messages and datagrams carry it: the statistics of an empty window
    are inf, and 0 goes out instead (the counters say the window was empty)."""
    return value if math.isfinite(value) else 0.0


@dataclass(frozen=True)
class LinkStatus:
    """Link statistics over the quality window; latencies and jitter in s."""

    mode: Mode
    quality: Quality
    reason: StopReason
    last_fault: str
    cycles: int
    answered: int
    consecutive_misses: int
    total_misses: int
    bridged: int
    late: int
    duplicates: int
    unknown_stamps: int
    rejected: int
    saturated: int
    faults: int
    answer_rate: float
    miss_rate: float
    latency_mean: float
    latency_p50: float
    latency_p99: float
    latency_max: float
    jitter: float


@dataclass(frozen=True)
class InterfaceStatistics:
    """The link figures of one FRI packet; latency and jitter [s], inf while none answered."""

    mode: Mode
    quality: Quality
    answer_rate: float
    latency: float
    jitter: float
    miss_rate: float
    miss_counter: int


_DROP_LEVELS = {"UNACCEPTABLE": Quality.UNACCEPTABLE, "BAD": Quality.BAD}


class LatencyWindow:
    """The last ``size`` cycles' in-time flags and latencies, with running sums of the
    latencies of the answers that came in time.

    Why: the quality is judged every cycle; a pass of numpy over the window each time cost
    the simulator's cycle more than its physics (docs/performance.md). Sums are kept in
    integer nanoseconds, so they never drift however long the run. A late answer's latency is
    kept for the statistics (p50, p99, max) but not summed: the KRC never used that answer, the
    cycle is a miss (answer rate), and counting its milliseconds into the latency mean and
    jitter as well would judge one stall twice (docs/performance.md: one 5 ms stall of this
    VM then dropped even the floor loop out of command mode).
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self.in_time = [False] * size
        self.answered = 0  # in-time flags set
        self.latency = [math.nan] * size  # [s], NaN where a cycle has none (yet)
        self._latency_ns: list[int | None] = [None] * size
        self._n = self._sum_ns = self._square_ns = 0

    def set_in_time(self, slot: int, in_time: bool) -> None:
        self.answered += in_time - self.in_time[slot]
        self.in_time[slot] = in_time

    def set_latency(self, slot: int, latency: float, in_time: bool = True) -> None:
        """Latency [s] of the answer to a slot's cycle, in the sums if ``in_time``; NaN
        clears it."""
        old = self._latency_ns[slot]
        if old is not None:
            self._n, self._sum_ns, self._square_ns = (self._n - 1, self._sum_ns - old,
                                                      self._square_ns - old * old)
        new = None if math.isnan(latency) or not in_time else round(latency * 1e9)
        if new is not None:
            self._n, self._sum_ns, self._square_ns = (self._n + 1, self._sum_ns + new,
                                                      self._square_ns + new * new)
        self._latency_ns[slot] = new
        self.latency[slot] = latency

    def mean_and_jitter(self) -> tuple[float, float]:
        """Mean and standard deviation [s] of the window's in-time latencies; inf if none."""
        n = self._n
        if n == 0:
            return math.inf, math.inf
        variance_ns2 = (n * self._square_ns - self._sum_ns * self._sum_ns) / (n * n)
        return self._sum_ns / n * 1e-9, math.sqrt(max(variance_ns2, 0.0)) * 1e-9

    def sorted_latencies(self) -> list[float]:
        """The window's latencies [s] in ascending order, NaN left out."""
        return sorted([v for v in self.latency if not math.isnan(v)])


class FriLink:
    """The KRC side of the FRI link for one robot.

    Per cycle the node calls ``state_sent(stamp, now)`` when it publishes a state and
    ``tick(now, q, qd)`` to close the cycle: once its answer is in, or at the cycle boundary
    at the latest; ``on_command`` whenever a command arrives. ``tick`` returns the
    ``CycleDecision`` to apply to the plant. An answer repeated after an early close, before
    the next state goes out, is still a duplicate (it came in time), not a late one.
    """

    def __init__(self, params: SimParameters, limits: JointLimits) -> None:
        self._p = params
        self._limits = limits
        self._n = len(limits.names)
        self._effort = np.asarray(limits.effort, dtype=float)
        self._effort_negative = -self._effort
        self._velocity_list = [float(v) for v in limits.velocity]
        self._lower_list = [float(v) for v in limits.lower]
        self._upper_list = [float(v) for v in limits.upper]
        self._drop_level = _DROP_LEVELS[params.quality_drop_level]
        window = params.quality_window
        self._window = LatencyWindow(window)
        self._mode = Mode.MONITOR
        self._reason = StopReason.STARTUP
        self._last_fault = ""
        self._quality = Quality.UNACCEPTABLE
        self._cycle = 0
        self._pending: Hashable | None = None
        self._closed: Hashable | None = None  # the answered stamp of the last tick, until the
        # next state is sent
        self._sent: dict[Hashable, tuple[int, float]] = {}
        self._answer: NDArray[np.float64] | None = None
        self._pending_late = False  # the pending state's answer came, a cycle late
        self._held = np.zeros(self._n)
        self._good_streak = 0
        self.last_latency = math.nan  # [s] of the last command answering a sent state
        self._counts = dict.fromkeys(
            ("answered", "consecutive_misses", "total_misses", "bridged", "late", "duplicates",
             "unknown_stamps", "rejected", "saturated", "faults"), 0)

    @property
    def mode(self) -> Mode:
        """Current FRI mode."""
        return self._mode

    def state_sent(self, stamp: Hashable, now: float) -> None:
        """Register the state just published with ``stamp`` at time ``now`` [s].

        Its answer is in time if it arrives before the next ``tick``.
        """
        if stamp in self._sent:
            raise FriError(f"state stamp {stamp!r} was already sent")
        self._pending = stamp
        self._closed = None
        self._answer = None
        self._pending_late = False
        self._sent[stamp] = (self._cycle, now)
        while len(self._sent) > self._window.size:
            del self._sent[next(iter(self._sent))]

    def on_command(self, stamp: Hashable, tau: Sequence[float] | NDArray[np.float64],
                   now: float) -> CommandVerdict:
        """Receive a torque command [N*m] answering the state ``stamp``, at time ``now`` [s]."""
        tau_array = np.asarray(tau, dtype=float)
        if tau_array.shape != (self._n,) or not all_finite(tau_array):
            self._counts["rejected"] += 1
            return CommandVerdict.REJECTED
        sent = self._sent.get(stamp)
        if sent is None:
            self._counts["unknown_stamps"] += 1
            return CommandVerdict.UNKNOWN_STAMP
        cycle, sent_time = sent
        latency = max(0.0, now - sent_time)
        self.last_latency = latency
        if stamp == self._closed:
            self._counts["duplicates"] += 1
            return CommandVerdict.DUPLICATE
        if stamp != self._pending or latency >= self._p.cycle_time:
            # Late, whoever stalled: a whole cycle after its state, an answer the simulator
            # takes before its overdue ``tick`` came no sooner than one taken after it.
            self._counts["late"] += 1
            self._pending_late |= stamp == self._pending
            if self._cycle - cycle < self._window.size:  # its slot is not reused yet
                self._window.set_latency(cycle % self._window.size, latency, in_time=False)
            return CommandVerdict.LATE
        if self._answer is not None:
            self._counts["duplicates"] += 1
            return CommandVerdict.DUPLICATE
        self._answer = tau_array.copy()
        self._window.set_latency(cycle % self._window.size, latency)
        return CommandVerdict.ACCEPTED

    def tick(self, now: float, q: NDArray[np.float64] | None = None,
             qd: NDArray[np.float64] | None = None) -> CycleDecision:
        """Close the cycle at time ``now`` [s] and decide the torque for the next one.

        ``q`` [rad] and ``qd`` [rad/s], the measured state, feed the limit monitoring.
        """
        del now  # the cycle boundary is the deadline; time only enters through latencies
        answered = self._close_cycle()
        self._quality = self._compute_quality()
        violation = self._limit_violation(q, qd)
        previous_mode = self._mode
        if self._mode is Mode.COMMAND:
            if violation is not None:
                self._stop(*violation)
            elif self._counts["consecutive_misses"] >= self._p.max_consecutive_misses:
                self._stop(StopReason.COMMAND_TIMEOUT,
                           f"{self._counts['consecutive_misses']} consecutive missed cycles")
            elif self._quality <= self._drop_level:
                self._stop(StopReason.QUALITY, f"quality {self._quality.name}")
        else:
            good = self._quality >= Quality.OK and violation is None
            self._good_streak = self._good_streak + 1 if good else 0
            if answered and self._good_streak >= self._p.command_mode_entry_cycles:
                self._mode = Mode.COMMAND
                self._reason = StopReason.NONE
        saturated = False
        bridged = False
        if self._mode is Mode.COMMAND:
            if answered and self._answer is not None:
                # np.clip's own value, by two ufuncs: np.clip costs 4 µs here
                self._held = np.minimum(np.maximum(self._answer, self._effort_negative),
                                        self._effort)
                saturated = bool((self._held != self._answer).any())  # finite (on_command)
                self._counts["saturated"] += int(saturated)
            else:
                bridged = True
                self._counts["bridged"] += 1
            tau = self._held.copy()
        else:
            tau = np.zeros(self._n)
        tau.setflags(write=False)
        self._closed = self._pending if answered else None
        self._answer = None
        self._pending = None
        decision = CycleDecision(
            cycle=self._cycle, mode=self._mode, quality=self._quality, tau=tau,
            braking=self._mode is Mode.MONITOR, answered=answered, bridged=bridged,
            saturated=saturated, mode_changed=self._mode is not previous_mode,
            reason=self._reason, consecutive_misses=self._counts["consecutive_misses"],
            total_misses=self._counts["total_misses"])
        self._cycle += 1
        return decision

    def status(self) -> LinkStatus:
        """Statistics of the last ``quality_window`` cycles and the running counters."""
        latencies = self._window.sorted_latencies()
        if latencies:
            p50, p99, lat_max = nearest_rank_sorted(latencies, (50.0, 99.0, 100.0))
        else:
            p50 = p99 = lat_max = math.inf
        lat_mean, jitter = self._window.mean_and_jitter()
        answer_rate = self._answer_rate()
        seen = min(self._cycle, self._window.size)
        misses_in_window = seen - self._window.answered
        c = self._counts
        return LinkStatus(
            mode=self._mode, quality=self._quality, reason=self._reason,
            last_fault=self._last_fault, cycles=self._cycle, answered=c["answered"],
            consecutive_misses=c["consecutive_misses"], total_misses=c["total_misses"],
            bridged=c["bridged"], late=c["late"], duplicates=c["duplicates"],
            unknown_stamps=c["unknown_stamps"], rejected=c["rejected"],
            saturated=c["saturated"], faults=c["faults"], answer_rate=answer_rate,
            miss_rate=misses_in_window / seen if seen else 0.0, latency_mean=lat_mean,
            latency_p50=p50, latency_p99=p99, latency_max=lat_max, jitter=jitter)

    def interface_statistics(self) -> InterfaceStatistics:
        """What the KRC reports in every FRI packet (``tFriIntfState``): `status` without its
        percentiles, cheap enough to call every cycle."""
        latency, jitter = self._window.mean_and_jitter()
        seen = min(self._cycle, self._window.size)
        return InterfaceStatistics(
            mode=self._mode, quality=self._quality, answer_rate=self._answer_rate(),
            latency=latency, jitter=jitter,
            miss_rate=(seen - self._window.answered) / seen if seen else 0.0,
            miss_counter=self._counts["total_misses"])

    def _close_cycle(self) -> bool:
        """Record whether this cycle's state was answered in time; update the miss counters.

        A cycle in which no state was sent (the first ``tick``) is neither answered nor missed.
        """
        slot = self._cycle % self._window.size
        answered = self._pending is not None and self._answer is not None
        self._window.set_in_time(slot, answered)
        if not answered and not self._pending_late:
            self._window.set_latency(slot, math.nan)  # a late answer may still fill it in
        if answered:
            self._counts["answered"] += 1
            self._counts["consecutive_misses"] = 0
        elif self._pending is not None:
            self._counts["total_misses"] += 1
            self._counts["consecutive_misses"] += 1
        return answered

    def _answer_rate(self) -> float:
        """In-time answers over the full window: unseen start-up cycles count as unanswered."""
        return self._window.answered / self._window.size

    def _compute_quality(self) -> Quality:
        mean, std = self._window.mean_and_jitter()
        if math.isinf(mean):
            return Quality.UNACCEPTABLE
        rate = self._answer_rate()
        latency = mean / self._p.cycle_time
        jitter = std / self._p.cycle_time
        p = self._p
        for level, min_rate, max_latency, max_jitter in (
            (Quality.PERFECT, p.answer_rate_perfect, p.latency_perfect, p.jitter_perfect),
            (Quality.OK, p.answer_rate_ok, p.latency_ok, p.jitter_ok),
            (Quality.BAD, p.answer_rate_bad, p.latency_bad, p.jitter_bad),
        ):
            if rate >= min_rate and latency <= max_latency and jitter <= max_jitter:
                return level
        return Quality.UNACCEPTABLE

    def _limit_violation(self, q: NDArray[np.float64] | None,
                         qd: NDArray[np.float64] | None) -> tuple[StopReason, str] | None:
        """KRC axis monitoring: speed above the limit, or moving further out of the range.

        On Python floats: seven comparisons in a loop cost a fifth of the numpy calls on
        7-vectors they replaced (3 against 7-8 µs, `timeit`)."""
        if not self._p.limit_monitoring or qd is None:
            return None
        speeds = np.asarray(qd, dtype=float).tolist()
        for i, (v, limit) in enumerate(zip(speeds, self._velocity_list, strict=True)):
            if abs(v) > limit:  # the first one
                return (StopReason.VELOCITY_LIMIT,
                        f"{self._limits.names[i]} at {v:.3f} rad/s, limit {limit:.3f} rad/s")
        if q is None:
            return None
        for i, (x, v, lower, upper) in enumerate(zip(np.asarray(q, dtype=float).tolist(), speeds,
                                                     self._lower_list, self._upper_list,
                                                     strict=True)):
            if (x > upper and v > 0.0) or (x < lower and v < 0.0):
                return (StopReason.POSITION_LIMIT,
                        f"{self._limits.names[i]} at {x:.4f} rad moving out of "
                        f"[{lower:.4f}, {upper:.4f}] rad")
        return None

    def _stop(self, reason: StopReason, message: str) -> None:
        """Fall back to MONITOR mode with the brakes closed (the FRI safe state)."""
        self._mode = Mode.MONITOR
        self._reason = reason
        self._last_fault = f"{reason.value}: {message}"
        self._good_streak = 0
        self._counts["faults"] += 1
        self._held = np.zeros(self._n)
