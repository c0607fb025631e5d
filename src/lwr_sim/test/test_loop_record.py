"""LoopRecord: every cycle counted in fixed-size histograms, percentiles, JSON round trip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lwr_sim.loop_record import MAX_BINNED_US, Histogram, LoopRecord


def test_histogram_percentiles_are_the_upper_bin_edges_and_max_is_exact() -> None:
    h = Histogram()
    for v in np.arange(1000) + 0.5:  # 0.5 .. 999.5 µs, one per bin
        h.add(float(v))
    assert h.n == 1000
    assert h.percentile(50) == 500.0
    assert h.percentile(99) == 990.0
    assert h.max_us == 999.5
    assert np.isnan(Histogram().percentile(50))


def test_values_beyond_the_last_bin_go_to_the_overflow_bin() -> None:
    h = Histogram()
    h.add(5e6)
    assert h.counts[MAX_BINNED_US] == 1 and h.max_us == 5e6
    assert h.percentile(100) == 5e6


def test_record_writes_periods_latencies_and_one_row_per_second(tmp_path: Path) -> None:
    record = LoopRecord(1e-3)
    for k in range(2501):
        record.state_sent(k * 1e-3)
        record.command(2e-4)
    path = tmp_path / "record.json"
    record.write(path, {"cycles": 2501})
    data = json.loads(path.read_text())
    assert data["cycles"] == 2501
    assert data["period"]["n"] == 2500 and data["latency"]["n"] == 2501
    assert data["period"]["p50_us"] == pytest.approx(1000.0, abs=1.0)
    assert data["latency"]["p99_us"] == pytest.approx(200.0, abs=1.0)
    assert len(data["seconds"]["t_s"]) == 2
    assert data["wall_s"] == pytest.approx(2.5)


def test_command_mode_fraction_counts_from_the_first_entry() -> None:
    record = LoopRecord(1e-3)
    assert math.isnan(record.command_mode_fraction)
    for k, in_command in enumerate([False] * 5 + [True] * 8 + [False] * 2):
        record.cycle_closed(in_command, k * 1e-3)
    assert record.cycles_since_command == 10
    assert record.command_mode_fraction == 0.8
    assert record.first_command_s == 5e-3  # the entry, on the clock the cycles came with
