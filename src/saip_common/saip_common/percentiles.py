"""Percentiles of a short window, for the nodes' 1 kHz threads: nearest rank.

Why not ``np.percentile``: its first call imports ``numpy.ma`` (11-16 ms on the project's
2-core machine). The controller called it first in its loop, one second after start, for its
first /diagnostics report: eleven states went unanswered and the link fell to MONITOR, at every
start (docs/performance.md). Each later call still costs 150-220 µs, against 14 µs for the
partition below. ROS-free.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def nearest_rank(values: NDArray[np.float64], percents: Sequence[float]) -> list[float]:
    """For each p in ``percents`` (0 < p <= 100), the smallest of ``values`` with at least
    p % of them at or below it (the nearest-rank percentile); ``values`` must not be empty."""
    ranks = _ranks(values.size, percents)
    ordered = np.partition(values, ranks)
    return [float(ordered[k]) for k in ranks]


def nearest_rank_sorted(ordered: Sequence[float], percents: Sequence[float]) -> list[float]:
    """`nearest_rank` of values already in ascending order (a sorted list of Python floats).

    Why: for the simulator's 100-cycle latency window, ``sorted`` of the list it keeps costs
    3.5 µs, where building the array and partitioning it cost 14 (`timeit`)."""
    return [float(ordered[k]) for k in _ranks(len(ordered), percents)]


def _ranks(n: int, percents: Sequence[float]) -> list[int]:
    """The 0-based index of each nearest-rank percentile among n ordered values."""
    if n == 0:
        raise ValueError("no values")
    return [min(max(math.ceil(p / 100.0 * n), 1), n) - 1 for p in percents]
