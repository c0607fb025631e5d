"""Issue #16's reproduction: the active power of the torque sent, against P_max and against the
reported `power_manipulator`, over random states at stiff springs.

A script that prints figures (the fixed case of `test_safety_claims.py` runs the same
sampling). One fresh controller per sample, gravity compensated by the robot (the default),
so the active torque sent is `tau_applied`. Usage:

    python -m tools.power_audit [--samples 3000] [--seed 16]
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from lwr_description import urdf_path
from saip_controller.core import (
    RobotModel,
    SaipController,
    SaipOutput,
    SaipParameters,
    SaipTarget,
    apply_changes,
)

DT = 1e-3
#: The issue's parameters: stiff springs inside the ceilings, the rest default.
ISSUE_16_CHANGES: dict[str, object] = {
    "stiffness_translational": (20_000.0,) * 3,
    "stiffness_rotational": (2_000.0,) * 3,
    "e_max": 100.0,
    "p_max": 5.0,
}
#: |q̇_i| bound of the sampled states [rad/s].
QD_MAX = 1.5


class Sample(NamedTuple):
    """One step at a random state: its inputs and what the controller returned."""

    q: np.ndarray
    qd: np.ndarray
    out: SaipOutput


def samples(model: RobotModel, params: SaipParameters, count: int, seed: int) -> Iterator[Sample]:
    """``count`` steps, each of a fresh controller: q uniform in the URDF ranges, q̇ uniform in
    [−QD_MAX, QD_MAX], the target the tool pose of another uniform configuration."""
    rng = np.random.default_rng(seed)
    lo, hi = model.limits.position_lower, model.limits.position_upper
    for _ in range(count):
        q, qd = rng.uniform(lo, hi), rng.uniform(-QD_MAX, QD_MAX, model.nv)
        target = SaipTarget(model.compute(rng.uniform(lo, hi), np.zeros(model.nv)).H_t0)
        yield Sample(q, qd, SaipController(model, params).step(q, qd, target, DT))


def main() -> None:
    """Count clipped samples, P_applied > P_max, and reports that differ from P_applied."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=16)
    args = parser.parse_args()
    params = apply_changes(SaipParameters(), ISSUE_16_CHANGES)
    model = RobotModel(urdf_path())
    clipped = 0
    over: list[tuple[float, float]] = []  # (P_applied, reported) where P_applied > P_max
    misreported = 0
    for s in samples(model, params, args.samples, args.seed):
        P_applied = float(s.out.tau_applied.dot(s.qd))  # gravity by the robot: all active
        clipped += bool(s.out.torque_saturated.any())
        if P_applied > params.p_max * (1.0 + 1e-9):
            over.append((P_applied, s.out.power_manipulator))
        misreported += not np.isclose(s.out.power_manipulator, P_applied, rtol=1e-9, atol=1e-9)
    worst = sorted(over, reverse=True)[:3]
    print(f"{args.samples} samples (seed {args.seed}), P_max {params.p_max:g} W: "
          f"torque limits active in {clipped}; P_applied > P_max in {len(over)}"
          + (f" (worst {', '.join(f'{p:.1f}' for p, _ in worst)} W, reported "
             f"{', '.join(f'{r:.1f}' for _, r in worst)} W)" if over else "")
          + f"; power_manipulator ≠ P_applied in {misreported}")


if __name__ == "__main__":
    main()
