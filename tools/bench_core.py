"""Per-step cost of the SAIP step (saip_controller.core) at random states: p50/p99/max in µs.

A script that prints figures, not a timed test. It measures the installed packages (``make
setup`` after an edit: idempotent, seconds when little changed). Usage:

    python -m tools.bench_core [--steps 20000] [--feedforward] [--gc-off] [--urdf PATH]
                               [--pace back-to-back|sleep|spin] [--cpu N] [--rt] [--plain]

``--gc-off`` runs the timed loop as the controller node runs its hot loop
(`saip_common.hot_loop.GcPacer`): everything collected and frozen first, automatic collection
off, the young generations collected every 1000 steps between two timed steps. Without it the
collector runs whenever allocations trigger it, inside a timed step.

``--pace`` starts each step at a 1 ms slot, as the node steps each state: ``sleep`` waits for
the slot as the node waits for its state (the CPU idles in between), ``spin`` polls the clock
(the CPU never idles); the default runs the steps back to back. ``--cpu`` pins the process
and ``--rt`` applies the node's real-time settings (`saip_common.realtime`: SCHED_FIFO 50,
memory locked, cpu_dma_latency 0); ``--pace spin --rt`` holds its CPU for the whole run (up
to the kernel's real-time throttling, ``sched_rt_runtime_us``). Why: a step after an idle
millisecond costs more than one run back to back (docs/performance.md, "One idle
millisecond"). ``--plain`` times the plain form, which `compiled_step` replaces where it
covers the step (docs/performance.md, "The step compiled").
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import saip_controller.core
from lwr_description import urdf_path
from saip_common.hot_loop import GcPacer
from saip_common.realtime import RealtimeParameters, apply_realtime
from saip_controller.core import (
    JointReference,
    RobotModel,
    SaipController,
    SaipParameters,
    SaipTarget,
    apply_changes,
)

DT = 1e-3


def _wait_until(slot: float, sleep: bool) -> None:
    """Until ``slot`` [s, monotonic]: asleep (the CPU idles) or polling the clock."""
    if sleep:
        time.sleep(max(0.0, slot - time.monotonic()))
    while time.monotonic() < slot:
        pass


def _arguments() -> argparse.Namespace:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--feedforward", action="store_true", help="with a joint reference")
    parser.add_argument(
        "--gc-off", action="store_true",
        help="GC as in the controller node's hot loop: frozen, off, young generations "
             "collected between steps every 1000 steps",
    )
    parser.add_argument(
        "--urdf", type=Path, default=urdf_path()
    )
    parser.add_argument("--pace", choices=("back-to-back", "sleep", "spin"),
                        default="back-to-back", help="each step at a 1 ms slot (see above)")
    parser.add_argument("--cpu", type=int, default=-1, help="the CPU to run on; -1: any")
    parser.add_argument("--rt", action="store_true", help="the loop nodes' real-time settings")
    parser.add_argument("--plain", action="store_true",
                        help="the plain form only (no compiled_step), which it is tested against")
    return parser.parse_args()


def main() -> None:
    """Time `SaipController.step` over random (q, q̇) and targets; print the percentiles."""
    args = _arguments()
    report = apply_realtime(RealtimeParameters(
        thread_priority=50 if args.rt else 0, cpu_affinity=args.cpu, timer_slack=1,
        lock_memory=args.rt, cpu_dma_latency=0 if args.rt else -1), warn=print)

    model = RobotModel(args.urdf)
    params = apply_changes(SaipParameters(), {"feedforward_enabled": args.feedforward})
    controller = SaipController(model, params, compiled=not args.plain)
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
    pacer = GcPacer() if args.gc_off else None  # as the nodes' cycle
    slot = time.monotonic() + DT
    try:
        for k in range(args.steps):
            q, qd, target = qs[k], qds[k], targets[k % 16]
            if args.pace != "back-to-back":
                slot += DT
                _wait_until(slot, sleep=args.pace == "sleep")
            start = clock()
            controller.step(q, qd, target, DT)
            cost[k] = clock() - start
            if pacer is not None:
                pacer.cycle_done()  # between two steps, untimed
    finally:
        if pacer is not None:
            pacer.stop()
    cost *= 1e-3
    p50, p99 = np.percentile(cost, (50, 99))
    core = Path(saip_controller.core.__file__).resolve().parent
    print(
        f"SAIP step ({'plain' if args.plain or args.feedforward else 'compiled'} form), "
        f"{args.steps} steps at random states"
        f"{' with feedforward' if args.feedforward else ''}, "
        f"GC {'off as in the node (--gc-off)' if args.gc_off else 'automatic'}, "
        f"{args.pace}{'' if args.pace == 'back-to-back' else ' to 1 ms slots'}"
        f"{f', CPU {args.cpu}' if args.cpu >= 0 else ''}"
        f"{f', SCHED_FIFO {report.priority}' if report.priority else ''}: "
        f"p50 {p50:.1f} µs, p99 {p99:.1f} µs, max {cost.max():.1f} µs (target p99 ≤ 50 µs)\n"
        f"  load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
        f"core: {core}"
    )


if __name__ == "__main__":
    main()
