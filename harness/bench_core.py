"""Per-step cost of the SAIP step (saip_controller.core) at random states: p50/p99/max in µs.

A script that prints figures, not a timed test. Usage:

    python harness/bench_core.py [--steps 20000] [--feedforward] [--urdf PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
try:
    import saip_controller.core  # noqa: F401
except ImportError:  # not installed: the source tree (the core needs saip_common too)
    sys.path[:0] = [str(ROOT / "src" / "saip_controller"), str(ROOT / "src" / "saip_common")]

from saip_controller.core import (  # noqa: E402
    JointReference,
    RobotModel,
    SaipController,
    SaipParameters,
    SaipTarget,
    apply_changes,
)

DT = 1e-3


def main() -> None:
    """Time `SaipController.step` over random (q, q̇) and targets; print the percentiles."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--feedforward", action="store_true", help="with a joint reference")
    parser.add_argument(
        "--urdf", type=Path, default=ROOT / "src" / "lwr_sim" / "urdf" / "lwr4plus.urdf"
    )
    args = parser.parse_args()

    model = RobotModel(args.urdf)
    params = apply_changes(SaipParameters(), {"feedforward_enabled": args.feedforward})
    controller = SaipController(model, params)
    rng = np.random.default_rng(args.seed)
    lo, hi = model.limits.position_lower, model.limits.position_upper
    qs = rng.uniform(0.9 * lo, 0.9 * hi, (args.steps, model.nv))
    qds = rng.uniform(-1.0, 1.0, (args.steps, model.nv))
    targets = []
    for _ in range(16):
        q_r = rng.uniform(0.9 * lo, 0.9 * hi)
        reference = JointReference(q_r, np.zeros(model.nv), np.zeros(model.nv))
        targets.append(SaipTarget(model.compute(q_r, np.zeros(model.nv)).H_t0, reference))

    for k in range(min(1000, args.steps)):  # warm-up
        controller.step(qs[k], qds[k], targets[k % 16], DT)
    cost = np.empty(args.steps)
    clock = time.perf_counter_ns
    for k in range(args.steps):
        q, qd, target = qs[k], qds[k], targets[k % 16]
        start = clock()
        controller.step(q, qd, target, DT)
        cost[k] = clock() - start
    cost *= 1e-3
    p50, p99 = np.percentile(cost, (50, 99))
    print(
        f"SAIP step, {args.steps} steps at random states"
        f"{' with feedforward' if args.feedforward else ''}: "
        f"p50 {p50:.1f} µs, p99 {p99:.1f} µs, max {cost.max():.1f} µs (target p99 ≤ 50 µs)"
    )


if __name__ == "__main__":
    main()
