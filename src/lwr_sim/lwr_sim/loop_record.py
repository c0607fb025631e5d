"""The whole run's timing as the simulator sees it: command latency and state period, every cycle.

Why: `FriLink` keeps only its quality window (100 cycles); a benchmark needs the distribution
over minutes. Fixed-size histograms (1 µs bins, one overflow bin, the exact maximum aside) keep
every cycle without growing, plus one summary row per second for plots over time. ROS-free.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

BIN_US = 1.0
MAX_BINNED_US = 20_000  # 20 cycles; anything later goes to the overflow bin


class Histogram:
    """Counts of values [µs] in 1 µs bins up to `MAX_BINNED_US`, with the exact maximum."""

    def __init__(self) -> None:
        self.counts = np.zeros(MAX_BINNED_US + 1, dtype=np.int64)
        self.max_us = 0.0
        self.n = 0

    def add(self, value_us: float) -> None:
        """Count one value (negative values count as 0)."""
        self.counts[min(max(int(value_us / BIN_US), 0), MAX_BINNED_US)] += 1
        self.max_us = max(self.max_us, value_us)
        self.n += 1

    def percentile(self, q: float) -> float:
        """The upper edge of the bin holding the q-th percentile [µs]; NaN if empty."""
        if self.n == 0:
            return math.nan
        rank = math.ceil(q / 100.0 * self.n)
        index = int(np.searchsorted(np.cumsum(self.counts), max(rank, 1)))
        if index == MAX_BINNED_US:  # the overflow bin: its only known edge is the maximum
            return self.max_us
        return min((index + 1) * BIN_US, self.max_us)

    def to_dict(self) -> dict[str, object]:
        """Sparse form: bin index -> count, plus the summary."""
        nonzero = np.flatnonzero(self.counts)
        return {
            "bin_us": BIN_US, "n": self.n, "max_us": self.max_us,
            "p50_us": self.percentile(50.0), "p99_us": self.percentile(99.0),
            "p999_us": self.percentile(99.9),
            "bins": {str(int(i)): int(self.counts[i]) for i in nonzero},
        }


class LoopRecord:
    """Latency of every command and period of every state, for the whole run [wall time]."""

    def __init__(self, cycle_time_s: float) -> None:
        self.cycle_us = cycle_time_s * 1e6
        self.latency = Histogram()
        self.period = Histogram()
        self.seconds: list[tuple[float, float, float]] = []  # (t [s], max |period-cycle|, max lat)
        self._first: float | None = None
        self._last: float | None = None
        self._second_start = 0.0
        self._second_jitter = 0.0
        self._second_latency = 0.0
        self.cycles_since_command = 0  # cycles closed since the link first entered COMMAND
        self.command_cycles = 0  # of which in COMMAND
        self.first_command_s: float | None = None  # wall time of that entry [s]

    def cycle_closed(self, in_command: bool, now_s: float) -> None:
        """The link closed a cycle in COMMAND mode or not (counted from the first entry)."""
        if in_command and self.first_command_s is None:
            self.first_command_s = now_s
        if self.first_command_s is not None:
            self.cycles_since_command += 1
            self.command_cycles += in_command

    @property
    def command_mode_fraction(self) -> float:
        """Share of the cycles in COMMAND since the first entry; NaN if it never entered."""
        if not self.cycles_since_command:
            return math.nan
        return self.command_cycles / self.cycles_since_command

    def state_sent(self, now_s: float) -> None:
        """A state went out at now_s [s]."""
        if self._last is None:
            self._first = self._second_start = now_s
        else:
            period_us = (now_s - self._last) * 1e6
            self.period.add(period_us)
            self._second_jitter = max(self._second_jitter, abs(period_us - self.cycle_us))
        self._last = now_s
        if now_s - self._second_start >= 1.0:
            self.seconds.append((self._second_start - (self._first or 0.0),
                                 self._second_jitter, self._second_latency))
            self._second_start, self._second_jitter, self._second_latency = now_s, 0.0, 0.0

    def command(self, latency_s: float) -> None:
        """A command answering one of our states arrived latency_s [s] after it went out."""
        latency_us = latency_s * 1e6
        self.latency.add(latency_us)
        self._second_latency = max(self._second_latency, latency_us)

    @property
    def wall_s(self) -> float:
        """Wall time from the first to the last state sent [s]."""
        if self._first is None or self._last is None:
            return 0.0
        return self._last - self._first

    def write(self, path: Path, counters: dict[str, int]) -> None:
        """The record and the link's counters as JSON."""
        data = {
            "cycle_us": self.cycle_us, "wall_s": self.wall_s, **counters,
            "command_mode_fraction": self.command_mode_fraction,
            "command_cycles": self.command_cycles,
            "cycles_since_command": self.cycles_since_command,
            "first_command_after_s": (None if self.first_command_s is None or self._first is None
                                      else self.first_command_s - self._first),
            # the same entry on the caller's clock (the node's: time.monotonic), so that another
            # process can time it from when it started the node (make bench's by_hand)
            "first_command_clock_s": self.first_command_s,
            "latency": self.latency.to_dict(), "period": self.period.to_dict(),
            "seconds": {"t_s": [s[0] for s in self.seconds],
                        "period_jitter_max_us": [s[1] for s in self.seconds],
                        "latency_max_us": [s[2] for s in self.seconds]},
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data))
