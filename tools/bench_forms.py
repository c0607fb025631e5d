"""The step's two hand-written float forms against the plain library forms: µs per call.

The SAIP step keeps a hand-tuned form only where it matters for the 1 kHz loop (issue 14): the
spatial spring's potential and wrench (`spatial_spring.spring_terms`, against the printed
matrix forms (3.6), (3.21) in numpy with Pinocchio's ``skew``/``unSkew``) and the wrench's
change of coordinates (`screw.wrench_to_base_rows`, against ``pin.SE3.act(pin.Force)``).
test_spatial_spring checks that each pair agrees. A script that prints figures, not a test;
like ``tools.bench_core`` it measures the installed packages. Usage:

    python -m tools.bench_forms [--calls 20000] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from saip_controller.core.screw import wrench_to_base_rows
from saip_controller.core.spatial_spring import CoStiffness, spring_terms


def _antisymmetric(A: np.ndarray) -> np.ndarray:
    return 0.5 * (A - A.T)


def printed_spring(H_td: np.ndarray, G: CoStiffness) -> tuple[float, float, float, np.ndarray]:
    """(3.21) and (3.6) as printed, on arrays: the plain form of `spring_terms`."""
    R, P = H_td[:3, :3], pin.skew(H_td[:3, 3])
    V_t = -0.25 * np.trace(P @ G.G_t @ P) - 0.25 * np.trace(P @ R @ G.G_t @ R.T @ P)
    V_o = np.trace(G.G_o) - np.trace(G.G_o @ R)
    V_c = np.trace(G.G_c @ R.T @ P)
    m = (-2 * _antisymmetric(G.G_o @ R) - _antisymmetric(G.G_t @ R.T @ P @ P @ R)
         - 2 * _antisymmetric(G.G_c @ P @ R))
    f = (-R.T @ _antisymmetric(G.G_t @ P) @ R - _antisymmetric(G.G_t @ R.T @ P @ R)
         - 2 * _antisymmetric(G.G_c @ R))
    return V_t, V_o, V_c, np.concatenate((pin.unSkew(m), pin.unSkew(f)))


def pinocchio_wrench_to_base(W_t: np.ndarray, H_t0: np.ndarray) -> np.ndarray:
    """Pinocchio's dual action of H_t^0, [m; f] in and out: the plain form of (3.9)."""
    acted = pin.SE3(H_t0).act(pin.Force(W_t[3:], W_t[:3]))
    return np.concatenate((acted.angular, acted.linear))


def per_call_us(calls: list[Callable[[], object]]) -> float:
    """Median over 5 rounds of the mean cost of one call [µs]."""
    rounds = []
    for _ in range(5):
        start = time.perf_counter_ns()
        for call in calls:
            call()
        rounds.append((time.perf_counter_ns() - start) / len(calls) / 1e3)
    return float(np.median(rounds))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    G = CoStiffness.from_stiffness(np.diag((1000.0,) * 3), np.diag((50.0,) * 3), np.zeros((3, 3)))
    poses = [pin.SE3.Random().homogeneous for _ in range(64)]
    wrenches = [rng.normal(size=6) for _ in range(64)]
    picks = [(poses[k % 64], wrenches[k % 61]) for k in range(args.calls)]
    rows = [(H.tolist(), W.tolist()) for H, W in picks]
    figures = {
        "spring_terms (floats)": per_call_us(
            [lambda H=H, r=r: spring_terms(H, G, r) for (H, _), (r, _) in zip(picks, rows,
                                                                            strict=True)]),
        "printed (3.6)/(3.21) (numpy)": per_call_us(
            [lambda H=H: printed_spring(H, G) for H, _ in picks]),
        "wrench_to_base_rows (floats)": per_call_us(
            [lambda r=r, w=w: wrench_to_base_rows(w, r) for r, w in rows]),
        "pin.SE3.act(pin.Force)": per_call_us(
            [lambda H=H, W=W: pinocchio_wrench_to_base(W, H) for H, W in picks]),
    }
    print(f"per call, {args.calls} calls, median of 5 rounds "
          f"(load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}):")
    for name, us in figures.items():
        print(f"  {name:32s} {us:6.2f} µs")


if __name__ == "__main__":
    main()
