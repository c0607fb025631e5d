"""``make demo``: the main job. Runs the demo scenario (config/demo.yaml, as installed) through
the real nodes over DDS.

lwr_sim and saip_controller run as separate processes; the scenario
is driven through topics and parameter services only (reach, collide with the phantom, lower
E_max live, return); the recorder writes the bag. From the bag come ``summary.json``, the
plots and a picture of the collision, all in ``out/demo/`` under the working directory.

Usage: ``ros2 run saip_experiments demo [--clock realtime|lockstep]
[--link dds|fri_udp|fri_udp_direct] [--scenario FILE] [--out DIR] [--bag-wall-time]``.
``--link fri_udp`` runs the loop through FRI 1.0 over UDP (lwr_sim as the KRC, lwr_fri as the
remote side) instead of DDS; ``fri_udp_direct`` lets the controller answer the datagrams
itself (no lwr_fri). The bag is on the run's clock, the simulated time
(`saip_experiments.runner`); ``--bag-wall-time`` records it on the system clock instead. DDS
discovery stays on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.

The default is real time, the loop paced by the wall clock as with a real arm (its figures in
``summary.json``'s ``loop``); ``--clock lockstep`` (``make demo LOCKSTEP=1``) is the
deterministic mode of the experiments and tests.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from saip_bringup.demo_set import installed_share
from saip_experiments.analysis import read_bag, run_summary
from saip_experiments.picture import render_instant, world_of
from saip_experiments.plots import standard_plots
from saip_experiments.runner import LINKS, LinkNotReadyError, RunResult, run_scenario
from saip_experiments.scenario import Scenario, ScenarioError, load_scenario

#: Command mode a real-time demo must hold for its figures to be the scenario's (issue #12's
#: target for the loop).
COMMAND_MODE_HELD = 0.999


def braked_run_warning(loop: dict) -> str | None:
    """What to tell the user when the link left command mode for part of a real-time run: the
    arm was braked then, so the energies, powers and contact are not the scenario's."""
    fraction = float(loop["command_mode_fraction"] or 0.0)
    if fraction >= COMMAND_MODE_HELD:
        return None
    return (f"warning: the FRI link was out of command mode, the arm braked, for "
            f"{1.0 - fraction:.1%} of the cycles ({loop['missed_cycles']} missed): this "
            "machine did not hold the 1 kHz loop in real time, so the figures below are of a "
            "partly braked run. --clock lockstep (make demo LOCKSTEP=1) gives the scenario's "
            "own; docs/performance.md has what this machine gives the loop.")


def loop_figures(record: dict) -> dict[str, object]:
    """The real-time loop as lwr_sim recorded every cycle of it (`lwr_sim.loop_record`)."""
    latency = record["latency"]
    return {
        "command_mode_fraction": record["command_mode_fraction"],
        "first_command_after_s": record["first_command_after_s"],
        "latency_p50_us": latency["p50_us"], "latency_p99_us": latency["p99_us"],
        "latency_max_us": latency["max_us"], "cycles": record["cycles"],
        "missed_cycles": record["total_misses"], "late_commands": record["late"],
        "state_rate_hz": record["cycles"] / record["wall_s"] if record["wall_s"] else 0.0,
    }


def report(result: RunResult, scenario: Scenario) -> dict[str, object]:
    """summary.json, plots and pictures of a finished run; returns the summary."""
    out = result.out_dir
    series = read_bag(result.bag)
    summary: dict[str, object] = {
        "scenario": scenario.name,
        "clock_mode": result.clock_mode,
        "link": result.link,
        "wall_time_s": round(result.wall_time_s, 2),
        "parameters": {"lwr_sim": dict(scenario.sim), "saip_controller": dict(scenario.controller)},
        **run_summary(series, result.event_cycles),
    }
    if result.loop_record is not None and result.loop_record.exists():
        summary["loop"] = loop_figures(json.loads(result.loop_record.read_text()))
    plots = standard_plots(series, result.event_cycles, out)
    pictures = []
    world = world_of(scenario) if scenario.render_at else None
    for instant in scenario.render_at:
        if instant == "peak_contact" and "contact_force_peak_t_s" in summary:
            t = float(summary["contact_force_peak_t_s"])  # type: ignore[arg-type]
        else:
            t = float(instant)
        name = f"scene_{instant.replace('.', '_')}.png"
        pictures.append(render_instant(world, series, t, out / name))  # type: ignore[arg-type]
    summary["files"] = {"bag": str(result.bag.relative_to(out)),
                        "plots": [p.name for p in plots], "pictures": [p.name for p in pictures]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clock", choices=("lockstep", "realtime"), default="realtime")
    parser.add_argument("--link", choices=LINKS, default="dds")
    parser.add_argument("--scenario", type=Path,
                        default=installed_share() / "config" / "demo.yaml")
    parser.add_argument("--out", type=Path, default=Path("out") / "demo")
    parser.add_argument("--bag-wall-time", action="store_true",
                        help="record the bag on the system clock (default: simulated time)")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        parser.error(str(exc))
    if args.out.exists():
        shutil.rmtree(args.out)  # results of one run only, never a mix
    start = time.monotonic()
    try:
        result = run_scenario(scenario, args.out, args.clock, wall_time_bag=args.bag_wall_time,
                              link=args.link)
    except LinkNotReadyError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 1
    summary = report(result, scenario)
    if "loop" in summary:
        loop = summary["loop"]
        print(f"  loop: command mode {loop['command_mode_fraction']:.4f} of the cycles, latency "
              f"p50 {loop['latency_p50_us']:.0f} / p99 {loop['latency_p99_us']:.0f} µs, "
              f"{loop['missed_cycles']} missed cycles")
        warning = braked_run_warning(loop)
        if warning is not None:
            print(f"demo: {warning}", file=sys.stderr)
    keys = ("energy_total_peak_j", "e_max_at_peak_j", "power_manipulator_peak_w",
            "p_max_at_peak_w", "contact_force_peak_n", "phantom_energy_j")
    for key in keys:
        if key in summary:
            print(f"  {key}: {summary[key]:.4g}")
    print(f"demo finished in {time.monotonic() - start:.0f} s; results in {args.out}/ "
          f"(summary.json, {', '.join(summary['files']['plots'])}, bag/)")  # type: ignore[index]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
