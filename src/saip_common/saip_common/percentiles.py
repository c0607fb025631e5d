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
    n = values.size
    if n == 0:
        raise ValueError("no values")
    ranks = [min(max(math.ceil(p / 100.0 * n), 1), n) - 1 for p in percents]
    ordered = np.partition(values, ranks)
    return [float(ordered[k]) for k in ranks]
