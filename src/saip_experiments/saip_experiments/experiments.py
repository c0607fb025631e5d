"""``make experiments``: the thesis' chapter 6 figures and Table 6.1, reproduced and judged.

Each experiment is one or more scenario files (``config/experiments/<variant>.yaml``) run
through the real nodes over DDS in lockstep (`saip_experiments.runner`), recorded to a bag, plotted,
and judged by properties checked on the recorded data. The performance/safety sweep
(Figs 6.6/6.7) uses the offline runner (`saip_experiments.offline`): same core, same world, exact
same torques, many times faster. Results go to ``out/experiments/<variant>/`` (bag, PNG
plots, scene pictures of collisions, summary.json with parameters and ``checks``) and
``out/experiments/REPORT.md``.

Usage: ``ros2 run saip_experiments experiments [NAME ...] [--offline]`` (NAME: an experiment or a
variant; ``--offline`` runs every scenario offline, for quick tuning).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from saip_bringup.demo_set import installed_share
from saip_controller.core import SCHEMA, SaipParameters
from saip_experiments.analysis import Series, in_command, read_bag, run_summary
from saip_experiments.offline import run_offline
from saip_experiments.picture import render_instant, world_of
from saip_experiments.plots import standard_plots
from saip_experiments.processes import apply_workspace_dds_defaults
from saip_experiments.runner import run_scenario
from saip_experiments.scenario import Scenario, load_scenario

SCENARIOS = installed_share() / "config" / "experiments"
OUT = Path("out") / "experiments"  # under the working directory
OFFLINE_STUDIES = ("fig6_06_07", "fig6_02_cost")  # offline sweeps beside the experiments
STATE = "/saip_controller/state"
# Injury thresholds of (3.11)/(3.12), for scale (notes/lwr4plus-and-fri.md)
HIP_NON_FRONTAL_W, HIP_FRONTAL_W = 10e3, 12e3
E_NECK_J, E_INFANT_J, E_ADULT_J = 35.0, 127.0, 517.0
ENERGY_TOL_J = 1e-6  # λ keeps E_tot ≤ E_max up to the one-period lag of the measured state
BALANCE_TOL_J = 1e-9

Check = dict[str, Any]
Results = dict[str, dict[str, Series]]


def check(name: str, value: float, limit: float, above: bool = False) -> Check:
    """One judged property: value ≤ limit (or ≥ with ``above``)."""
    passed = value >= limit if above else value <= limit
    return {"name": name, "passed": bool(passed), "value": float(value), "limit": float(limit)}


# --- quantities read from a run's series ---------------------------------------------------


def held_periods(series: dict[str, Series]) -> list[tuple[int, np.ndarray]]:
    """The periods k−1 → k over which the torque of state k−1 was held: (k's index in
    ``~/state``, q(k) − q(k−1) [rad]), for consecutive cycles whose joint states are both in."""
    state, joints = series[STATE], series["/joint_states"]
    q_at = dict(zip(np.round(joints.t * 1000).astype(int).tolist(), joints["position"],
                    strict=True))
    c = np.round(state.t * 1000).astype(int)
    return [(i, q_at[c[i]] - q_at[c[i - 1]]) for i in range(1, len(c))
            if c[i] - c[i - 1] == 1 and c[i] in q_at and c[i - 1] in q_at]


def tank_balance_error(series: dict[str, Series]) -> float:
    """max |ΔH_i + τ_tank,i(k−1)(q_i(k) − q_i(k−1))| over consecutive cycles [J] (4.9 booking).

    The tanks book exactly the held torque's work, so with no tank full this is rounding.
    """
    state = series[STATE]
    worst = 0.0
    for i, dq in held_periods(series)[1:]:  # the controller's first step books nothing
        dH = state["tank_energy"][i] - state["tank_energy"][i - 1]
        worst = max(worst, float(np.abs(dH + state["tau_tank"][i - 1] * dq).max()))
    return worst


def joint_work(series: dict[str, Series], t_from: float = 0.0) -> np.ndarray:
    """Σ_k τ_tank,i(k−1)(q_i(k) − q_i(k−1)) over the periods that start at t_from or later,
    per joint [J]: the controller's active work on each joint under the zero-order hold, done
    by the torques it computed from t_from on.

    The period ending at t_from is left out: its work is already booked in the tank energy
    the state of t_from reports, so ``joint_work(s, t) ≤ H(t)`` is the tanks' bound exactly.
    """
    state = series[STATE]
    work = np.zeros(state["tau_tank"].shape[1])
    for i, dq in held_periods(series):
        if state.t[i - 1] >= t_from - 1e-9:
            work += state["tau_tank"][i - 1] * dq
    return work


def _after(s: Series, t: float) -> np.ndarray:
    return s.t >= t


def contact_figures(series: dict[str, Series]) -> dict[str, float]:
    """Peak contact force [N], energy [J] and peak power [W] into the phantom (Table 6.1)."""
    summary = run_summary(series)
    return {"force_peak_n": summary.get("contact_force_peak_n", 0.0),
            "energy_j": summary.get("phantom_energy_j", 0.0),
            "power_peak_w": summary.get("phantom_power_peak_w", 0.0)}


def limits_hold(series: dict[str, Series]) -> list[Check]:
    state = series[STATE]
    return [check("E_tot ≤ E_max [J over]", float((state["energy_total"] - state["e_max"]).max()),
                  ENERGY_TOL_J),
            check("P_cm ≤ P_max [W over]",
                  float((state["power_manipulator"] - state["p_max"]).max()), ENERGY_TOL_J)]


def _in_command_after(series: dict[str, Series], t: float) -> float:
    link = series["/lwr_sim/link_status"]
    return float(np.mean(in_command(link["mode"][_after(link, t)])))


def _stops_after(series: dict[str, Series], t: float) -> int:
    """Times the link fell from COMMAND to MONITOR mode (the KRC stopped the arm) after t."""
    link = series["/lwr_sim/link_status"]
    commanding = in_command(link["mode"][_after(link, t)])
    return int(np.count_nonzero(commanding[:-1] & ~commanding[1:]))


def _controller_parameter(name: str, key: str) -> Any:
    """A controller parameter of scenario ``name``: its own value, else the schema's default."""
    return load_scenario(SCENARIOS / f"{name}.yaml").controller.get(
        key, getattr(SaipParameters(), key))


def _fault_time(name: str) -> float:
    """When scenario ``name`` injects its fault [s]: its event labelled as one."""
    (t,) = [e.t for e in load_scenario(SCENARIOS / f"{name}.yaml").events
            if "fault" in (e.label or "")]
    return t


# --- the experiments -----------------------------------------------------------------------


@dataclass(frozen=True)
class Experiment:
    """A thesis figure (or table): its scenario variants and how its behaviour is judged."""

    name: str
    thesis: str
    behaviour: str
    variants: tuple[str, ...]
    judge: Callable[[Results], dict[str, list[Check]]]
    plots: Callable[[Results, Path], list[Path]] | None = None


def _judge_6_1(r: Results) -> dict[str, list[Check]]:
    on, off = r["fig6_01_limits"], r["fig6_01_no_limits"]
    s_off = off[STATE]
    return {
        "fig6_01_limits": [*limits_hold(on), check(
            "energy limiter acted (fraction of cycles with λ < 1)",
            float(np.mean(on[STATE]["stiffness_scale"] < 1.0)), 0.01, above=True)],
        "fig6_01_no_limits": [
            check("without limiter E_tot exceeds E_max [J]", float(s_off["energy_total"].max()),
                  float(s_off["e_max"][0]), above=True),
            check("without limiter P_cm exceeds P_max [W]",
                  float(s_off["power_manipulator"].max()), float(s_off["p_max"][0]),
                  above=True)],
    }


def _tool_travel(series: dict[str, Series]) -> float:
    pose = series["/lwr_sim/tool_pose"]
    xyz = np.stack([pose[f"pose.position.{a}"] for a in "xyz"], axis=1)
    return float(np.ptp(xyz, axis=0).max())


def _judge_6_2(r: Results) -> dict[str, list[Check]]:
    s = r["fig6_02_periodic"]
    return {"fig6_02_periodic": [*limits_hold(s), check(
        "the tool follows the periodic motion (largest travel on one axis) [m]",
        _tool_travel(s), 0.05, above=True)]}


def _judge_collision(impedance: str, saip: str) -> Callable[[Results], dict[str, list[Check]]]:
    def judge(r: Results) -> dict[str, list[Check]]:
        imp, sa = contact_figures(r[impedance]), contact_figures(r[saip])
        return {
            impedance: [check("the arm hits the phantom: peak force [N]", imp["force_peak_n"],
                              1.0, above=True)],
            saip: [*limits_hold(r[saip]),
                   check("energy into the phantom, SAIP ≤ impedance [J]", sa["energy_j"],
                         imp["energy_j"]),
                   check("peak contact force, SAIP ≤ impedance [N]", sa["force_peak_n"],
                         imp["force_peak_n"])],
        }
    return judge


def _judge_6_5(r: Results) -> dict[str, list[Check]]:
    s = r["fig6_05_tank_power"]
    H_max = float(_controller_parameter("fig6_05_tank_power", "tank_energy_max")[0])
    return {"fig6_05_tank_power": [
        check("|ΔH_i + τ_tank,i Δq_i| per cycle [J]", tank_balance_error(s), BALANCE_TOL_J),
        check("no tank full (no dissipation to account) [J]",
              float(s[STATE]["tank_energy"].max()), H_max - 1e-6)]}


def _first_depleted(s: Series, joint: int, eps: float) -> float:
    idx = np.flatnonzero(s["tank_energy"][:, joint] <= eps)
    return float(s.t[idx[0]]) if idx.size else float("inf")


def _judge_depleted(name: str, mode: str | None) -> Callable[[Results], dict[str, list[Check]]]:
    def judge(r: Results) -> dict[str, list[Check]]:
        series = r[name]
        s = series[STATE]
        eps = float(_controller_parameter(name, "tank_epsilon"))
        H1 = s["tank_energy"][:, 0]
        checks = [check("A1's tank reaches ε [J]", float(H1.min()), eps),
                  check("A1's tank is not overdrawn (min H_1) [J]", float(H1.min()), -1e-3,
                        above=True)]
        depleted = s["tank_energy"][:, 0] <= eps
        if mode is None:
            checks.append(check("the depleted arm stops short of the setpoint: final error [m]",
                                float(s["position_error"][-1]), 0.02, above=True))
        elif mode == "hard":
            qd = series["/joint_states"]
            drawing = depleted & (s["tau_tank"][:, 0] * _qd_at(qd, s.t)[:, 0] > 1e-9)
            checks.append(check("hard: A1 delivers no positive power once H_1 ≤ ε "
                                "(cycles drawing)", float(drawing.sum()), 0.0))
        else:  # energy flowing back (τ_1 q̇_1 < 0) is always let through by (4.9)
            drawing = depleted & (s["tau_tank"][:, 0] * _qd_at(series["/joint_states"],
                                                               s.t)[:, 0] > 1e-9)
            fade = np.abs(s["tau_tank"][:, 0]) - np.abs(s["tau_desired"][:, 0]) * np.maximum(
                H1, 0.0) / eps
            checks.append(check("smooth: |τ_1| ≤ |τ_c1|·H_1/ε while H_1 ≤ ε and A1 draws "
                                "[N·m over]", float(fade[drawing].max(initial=0.0)), 1e-9))
        return {name: checks}
    return judge


def _qd_at(joints: Series, t: np.ndarray) -> np.ndarray:
    idx = np.clip(np.searchsorted(joints.t, t - 1e-7), 0, len(joints) - 1)
    return joints["velocity"][idx]


def _judge_6_9_10(r: Results) -> dict[str, list[Check]]:
    out = {**_judge_depleted("fig6_09_hard", "hard")(r),
           **_judge_depleted("fig6_10_smooth", "smooth")(r)}
    jump = {n: float(np.abs(np.diff(r[n][STATE]["tau_tank"][:, 0])).max())
            for n in ("fig6_09_hard", "fig6_10_smooth")}
    out["fig6_10_smooth"].append(check("smooth is continuous: largest step of τ_1, smooth ≤ "
                                       "hard [N·m]", jump["fig6_10_smooth"],
                                       jump["fig6_09_hard"]))
    return out


def _judge_6_11(r: Results) -> dict[str, list[Check]]:
    bad, good = r["fig6_11_out_of_control_no_tanks"], r["fig6_11_out_of_control_tanks"]
    t_f = _fault_time("fig6_11_out_of_control_tanks")
    s = good[STATE]
    H_at_fault = float(s["tank_energy"][s.at(t_f)].sum())
    return {
        "fig6_11_out_of_control_no_tanks": [check(
            "without tanks the arm runs away: the KRC stops it (times stopped after the "
            "fault)", _stops_after(bad, _fault_time("fig6_11_out_of_control_no_tanks")), 1,
            above=True)],
        "fig6_11_out_of_control_tanks": [
            check("with tanks the arm stays in command mode (fraction after the fault)",
                  _in_command_after(good, t_f), 0.999, above=True),
            check("work done by the controller after the fault ≤ Σ H_i at the fault [J]",
                  float(joint_work(good, t_f).sum()), H_at_fault + 1e-6)],
    }


def _judge_6_12_14(r: Results) -> dict[str, list[Check]]:
    out: dict[str, list[Check]] = {}
    bad = r["fig6_12_j3_out_of_control"]
    t_f = _fault_time("fig6_12_j3_out_of_control")
    qd_bad = np.abs(bad["/joint_states"]["velocity"][:, 2]).max()
    out["fig6_12_j3_out_of_control"] = [check(
        "J3 runs away without its tank: the KRC stops the arm (times stopped after the "
        "fault)", _stops_after(bad, t_f), 1, above=True)]
    depletion = {}
    for name in ("fig6_13_j3_shut_down", "fig6_14_j3_tank_loaded"):
        series = r[name]
        s = series[STATE]
        t_f, eps = _fault_time(name), float(_controller_parameter(name, "tank_epsilon"))
        H3_fault = float(s["tank_energy"][s.at(t_f), 2])
        depletion[name] = _first_depleted(s, 2, eps)
        work = float(joint_work(series, t_f)[2])
        out[name] = [
            check("J3's tank is drained to ε [J]", float(s["tank_energy"][-1, 2]), eps),
            check("work into J3 after the fault ≤ H_3 at the fault [J]", work, H3_fault + 1e-6),
            # the margin of the check above is H_3 at the end, by this identity: the tank
            # pays exactly the work, so a drained tank leaves a thin margin by design
            check("ledger: abs(work + H_3(end) − H_3(fault)), no tank full [J]",
                  abs(work + float(s["tank_energy"][-1, 2]) - H3_fault), 1e-9),
            check("H_3 never below 0, to the 1 µJ above (what makes work ≤ H_3(fault)) [J]",
                  float(s["tank_energy"][:, 2].min()), -1e-6, above=True),
            check("J3 speed stays below the runaway's [rad/s]",
                  float(np.abs(series["/joint_states"]["velocity"][:, 2]).max()),
                  float(qd_bad)),
            check("the arm stays in command mode (fraction after the fault)",
                  _in_command_after(series, t_f), 0.999, above=True)]
    out["fig6_14_j3_tank_loaded"].append(check(
        "a higher initial H_3 delays the shut-down: depletion time [s] vs Fig. 6.13's",
        depletion["fig6_14_j3_tank_loaded"], depletion["fig6_13_j3_shut_down"], above=True))
    return out


TABLE_VARIANTS = ("table6_1_impedance", "table6_1_e3_p3", "table6_1_e1_p1", "table6_1_e03_p05")


def _judge_table(r: Results) -> dict[str, list[Check]]:
    imp = contact_figures(r["table6_1_impedance"])
    out: dict[str, list[Check]] = {}
    for name in TABLE_VARIANTS:
        c = contact_figures(r[name])
        out[name] = [check("the arm reaches the phantom: peak contact force [N]",
                           c["force_peak_n"], 1.0, above=True),
                     check("energy into the phantom ≤ neck-fracture 35 J (3.12) [J]",
                           c["energy_j"], E_NECK_J),
                     check("peak power ≤ HIP 10 kW non-frontal (3.11) [W]", c["power_peak_w"],
                           HIP_NON_FRONTAL_W)]
        if name != "table6_1_impedance":
            out[name] += [*limits_hold(r[name]),
                          check("energy into the phantom ≤ plain impedance's [J]",
                                c["energy_j"], imp["energy_j"])]
    return out


def _plot_joint_field(r: Results, out: Path, variants: Sequence[str], field: str,
                      joints: Sequence[int], ylabel: str, name: str,
                      topic: str = STATE) -> list[Path]:
    fig, axes = plt.subplots(len(variants), 1, sharex=True, figsize=(8, 2.6 * len(variants)),
                             squeeze=False)
    for ax, variant in zip(axes[:, 0], variants, strict=True):
        s = r[variant][topic]
        for j in joints:
            ax.plot(s.t, s[field][:, j], label=f"joint {j + 1}")
        ax.set_title(variant, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("simulated time [s]")
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return [out / name]


def _plots_6_5(r: Results, out: Path) -> list[Path]:
    s = r["fig6_05_tank_power"][STATE]
    joints = r["fig6_05_tank_power"]["/joint_states"]
    power = s["tau_tank"] * _qd_at(joints, s.t)
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
    for i in range(power.shape[1]):
        axes[0].plot(s.t, s["tank_energy"][:, i], label=f"H_{i + 1}")
        axes[1].plot(s.t, power[:, i], label=f"τ_{i + 1} q̇_{i + 1}")
    axes[0].set_ylabel("tank energy [J]")
    axes[1].set_ylabel("joint power [W]")
    axes[1].set_xlabel("simulated time [s]")
    for ax in axes:
        ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(out / "fig6_05_tank_and_joint_power.png", dpi=110)
    plt.close(fig)
    return [out / "fig6_05_tank_and_joint_power.png"]


def _plots_6_9_10(r: Results, out: Path) -> list[Path]:
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(10, 5.5))
    for col, name in enumerate(("fig6_09_hard", "fig6_10_smooth")):
        s = r[name][STATE]
        axes[0, col].plot(s.t, s["tank_energy"][:, 0], label="H_1")
        axes[0, col].axhline(_controller_parameter(name, "tank_epsilon"), color="k",
                             linestyle="--", linewidth=0.8, label="ε")
        axes[1, col].plot(s.t, s["tau_desired"][:, 0], label="τ_c1", linewidth=0.8)
        axes[1, col].plot(s.t, s["tau_tank"][:, 0], label="τ_1 (after the tank)")
        axes[0, col].set_title(name, fontsize=9)
        axes[0, col].legend(fontsize=7)
        axes[1, col].legend(fontsize=7)
        axes[1, col].set_xlabel("simulated time [s]")
    axes[0, 0].set_ylabel("[J]")
    axes[1, 0].set_ylabel("[N·m]")
    fig.tight_layout()
    fig.savefig(out / "fig6_09_10_hard_vs_smooth.png", dpi=110)
    plt.close(fig)
    return [out / "fig6_09_10_hard_vs_smooth.png"]


EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment("fig6_01", "Fig. 6.1 energy and power limitation",
               "λ holds E_tot ≤ E_max, β and the power clamp P_cm ≤ P_max on a setpoint "
               "step; with the limiters off both are exceeded.",
               ("fig6_01_limits", "fig6_01_no_limits"), _judge_6_1),
    Experiment("fig6_02", "Fig. 6.2 energy and power limitation, periodic motion",
               "The limits hold during a periodic joint motion with feedforward (3.31), sent "
               "as one trajectory; μ keeps T_K, and so E_tot, below E_max whatever the "
               "reference does (the cost table below varies E_max).",
               ("fig6_02_periodic",), _judge_6_2),
    Experiment("fig6_03", "Fig. 6.3 periodic motion with a collision",
               "The phantom is put in the path of a periodic motion: SAIP transfers less "
               "energy and force into it than plain impedance control.",
               ("fig6_03_periodic_collision_impedance", "fig6_03_periodic_collision_saip"),
               _judge_collision("fig6_03_periodic_collision_impedance",
                                "fig6_03_periodic_collision_saip")),
    Experiment("fig6_04", "Fig. 6.4 reference tracking with a collision",
               "A setpoint behind the phantom's head: SAIP presses with less force and energy "
               "than plain impedance control.",
               ("fig6_04_collision_impedance", "fig6_04_collision_saip"),
               _judge_collision("fig6_04_collision_impedance", "fig6_04_collision_saip")),
    Experiment("fig6_05", "Fig. 6.5 energy tank and joint power",
               "Each tank's energy changes by exactly minus the work of its joint (4.9).",
               ("fig6_05_tank_power",), _judge_6_5, _plots_6_5),
    Experiment("fig6_08", "Fig. 6.8 depleted energy tank",
               "A1's tank runs down to ε on a turn about the base axis that, with the arm "
               "stretched, only A1 can make (from the upright start E1 turns about the same "
               "axis and would stand in for A1): A1 is left with the energy flowing back into "
               "its tank and the arm stops short of the setpoint.",
               ("fig6_08_depleted",), _judge_depleted("fig6_08_depleted", None)),
    Experiment("fig6_09_10", "Figs 6.9/6.10 hard cut vs smooth law at H_1 ≤ ε",
               "Hard: u_1 = 0, the joint is cut; smooth: the torque fades as H_1/ε, "
               "continuously.", ("fig6_09_hard", "fig6_10_smooth"), _judge_6_9_10,
               _plots_6_9_10),
    Experiment("fig6_11", "Fig. 6.11 manipulator out of control",
               "A faulty upper layer (negative damping on every joint): without tanks the arm "
               "runs away until the KRC's limit monitoring brakes it, again after each return "
               "to command mode (so the check counts the stops: the share of time stopped "
               "only measures how fast the runaway restarts after the 100-cycle re-entry); "
               "with tanks the work it can do is bounded by the tanks' energy and the joints' "
               "friction brings the arm to rest, in command mode.",
               ("fig6_11_out_of_control_no_tanks", "fig6_11_out_of_control_tanks"),
               _judge_6_11,
               lambda r, out: _plot_joint_field(
                   r, out, ("fig6_11_out_of_control_no_tanks", "fig6_11_out_of_control_tanks"),
                   "velocity", range(7), "q̇ [rad/s]", "fig6_11_joint_velocities.png",
                   "/joint_states")),
    Experiment("fig6_12_14", "Figs 6.12–6.14 joint E1 (J3) out of control, shut down by its "
               "tank, tank loaded higher",
               "A fault on J3 only: without tanks J3 runs away until the KRC stops the arm "
               "(stops counted, as in Fig. 6.11); with tanks J3's tank drains and J3 is "
               "virtually shut down while the arm keeps working; a higher initial H_3 "
               "delays the shut-down.",
               ("fig6_12_j3_out_of_control", "fig6_13_j3_shut_down", "fig6_14_j3_tank_loaded"),
               _judge_6_12_14,
               lambda r, out: [*_plot_joint_field(
                   r, out, ("fig6_12_j3_out_of_control", "fig6_13_j3_shut_down",
                            "fig6_14_j3_tank_loaded"), "velocity", (2,), "q̇_3 [rad/s]",
                   "fig6_12_14_j3_velocity.png", "/joint_states"), *_plot_joint_field(
                   r, out, ("fig6_13_j3_shut_down", "fig6_14_j3_tank_loaded"), "tank_energy",
                   (2,), "H_3 [J]", "fig6_13_14_j3_tank.png")]),
    Experiment("table6_1", "Table 6.1 safe human-robot interaction",
               "Collisions with the phantom: energy and peak power transferred fall with "
               "E_max/P_max and stay orders of magnitude below the injury thresholds "
               "(3.11)/(3.12).", TABLE_VARIANTS, _judge_table),
)

# --- the sweep (Figs 6.6/6.7), offline -----------------------------------------------------

SWEEP_E_MAX = (0.25, 0.5, 1.0, 2.0, 4.0)
SWEEP_P_MAX = (0.25, 0.5, 1.0, 2.0, 4.0)
SWEEP_BASE = "fig6_01_limits"


def _tracking_error(series: dict[str, Series], t_step: float) -> float:
    """Mean ‖p_t − p_d‖ over the run after the step [m]: the performance figure."""
    s = series[STATE]
    return float(s["position_error"][_after(s, t_step)].mean())


def run_sweep(out: Path) -> dict[str, Any]:
    """Figs 6.6/6.7: tracking error against E_max and P_max, offline (same torques as DDS)."""
    base = load_scenario(SCENARIOS / f"{SWEEP_BASE}.yaml")
    t_step = base.events[0].t
    error = np.zeros((len(SWEEP_E_MAX), len(SWEEP_P_MAX)))
    started = time.monotonic()
    for i, e in enumerate(SWEEP_E_MAX):
        for j, p in enumerate(SWEEP_P_MAX):
            scenario = dataclasses.replace(base, name=f"sweep_e{e}_p{p}",
                                           controller={**base.controller, "e_max": e, "p_max": p})
            run = run_offline(scenario, on_progress=lambda _: None)
            error[i, j] = _tracking_error(run.series, t_step)
    out.mkdir(parents=True, exist_ok=True)
    fig, (ax_e, ax_p) = plt.subplots(1, 2, figsize=(10, 4))
    for j, p in enumerate(SWEEP_P_MAX):
        ax_e.plot(SWEEP_E_MAX, error[:, j] * 100, marker="o", label=f"P_max {p:g} W")
    for i, e in enumerate(SWEEP_E_MAX):
        ax_p.plot(SWEEP_P_MAX, error[i, :] * 100, marker="o", label=f"E_max {e:g} J")
    for ax, label in ((ax_e, "E_max [J]"), (ax_p, "P_max [W]")):
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("mean position error after the step [cm]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "fig6_06_07_tradeoff.png", dpi=110)
    plt.close(fig)
    monotone_e = float(np.diff(error, axis=0).max())  # ≤ 0: more energy, better tracking
    monotone_p = float(np.diff(error, axis=1).max())
    summary = {
        "experiment": "fig6_06_07", "runner": "offline", "base_scenario": SWEEP_BASE,
        "wall_time_s": round(time.monotonic() - started, 1),
        "e_max_j": list(SWEEP_E_MAX), "p_max_w": list(SWEEP_P_MAX),
        "mean_position_error_m": error.tolist(),
        "checks": [check("tracking error does not grow with E_max (largest increase) [m]",
                         monotone_e, 1e-4),
                   check("tracking error does not grow with P_max (largest increase) [m]",
                         monotone_p, 1e-4)],
        "files": {"plots": ["fig6_06_07_tradeoff.png"]},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


# --- the feedforward energy limiter's cost on Fig. 6.2's motion, offline --------------------

COST_BASE = "fig6_02_periodic"
COST_E_MAX = (0.3, 0.6, 1.0, 1.5)  # 1.5 J: the scenario's own


def _cost_row(base: Scenario, e_max: float, limited: bool) -> dict[str, float]:
    scenario = dataclasses.replace(
        base, name=f"cost_e{e_max}_{'limited' if limited else 'thesis'}",
        controller={**base.controller, "e_max": e_max, "feedforward_energy_limited": limited})
    s = run_offline(scenario, on_progress=lambda _: None).series[STATE]
    tracking = _after(s, base.references[0].start)
    return {"e_max_j": e_max, "limited": limited,
            "position_error_mean_m": float(s["position_error"][tracking].mean()),
            "position_error_max_m": float(s["position_error"][tracking].max()),
            "energy_total_over_e_max_j": float((s["energy_total"] - s["e_max"]).max()),
            "feedforward_scale_min": float(s["feedforward_scale"].min()),
            "feedforward_limited_fraction": float(np.mean(s["feedforward_scale"] < 1.0))}


def run_cost(out: Path) -> dict[str, Any]:
    """What bounding the feedforward's energy (μ) costs in tracking on Fig. 6.2's periodic
    motion: each E_max with μ and with the thesis' unbounded feedforward, offline."""
    base = load_scenario(SCENARIOS / f"{COST_BASE}.yaml")
    started = time.monotonic()
    rows = [_cost_row(base, e, limited) for e in COST_E_MAX for limited in (True, False)]
    limited = [r for r in rows if r["limited"]]
    thesis = [r for r in rows if not r["limited"]]
    own = next(r for r in limited if r["e_max_j"] == float(base.controller["e_max"]))
    own_thesis = next(r for r in thesis if r["e_max_j"] == own["e_max_j"])
    summary = {
        "experiment": "fig6_02_cost", "runner": "offline", "base_scenario": COST_BASE,
        "wall_time_s": round(time.monotonic() - started, 1), "rows": rows,
        "checks": [
            check("with μ, E_tot ≤ E_max at every E_max (largest excess) [J]",
                  max(r["energy_total_over_e_max_j"] for r in limited), ENERGY_TOL_J),
            check("the thesis' feedforward exceeds E_max at the lowest E_max [J over]",
                  thesis[0]["energy_total_over_e_max_j"], ENERGY_TOL_J, above=True),
            check(f"cost at the scenario's E_max {own['e_max_j']:g} J: mean tracking error, "
                  "μ minus thesis [m]", own["position_error_mean_m"]
                  - own_thesis["position_error_mean_m"], 0.005)],
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _cost_section(out: Path) -> tuple[list[str], list[tuple[str, Check]]]:
    path = out / "fig6_02_cost" / "summary.json"
    if not path.is_file():
        return [], []
    s = json.loads(path.read_text())
    lines = ["## Fig. 6.2's motion: what E_max while tracking costs", "",
             "The feedforward energy limiter μ (README, mathematics) against the thesis' "
             "unbounded feedforward (`feedforward_energy_limited: false`) on "
             f"`{s['base_scenario']}`, E_max varied, offline ({s['wall_time_s']} s wall). "
             "Tracking error: ‖p_t − p_d‖ from the reference's start on.", "",
             "| E_max [J] | feedforward | mean error [cm] | max error [cm] | "
             "max E_tot − E_max [J] | min μ | cycles μ < 1 |", "|---|---|---|---|---|---|---|"]
    for r in s["rows"]:
        lines.append(f"| {r['e_max_j']:g} | {'μ (default)' if r['limited'] else 'thesis'} | "
                     f"{r['position_error_mean_m'] * 100:.2f} | "
                     f"{r['position_error_max_m'] * 100:.2f} | "
                     f"{r['energy_total_over_e_max_j']:.3g} | {r['feedforward_scale_min']:.3f} "
                     f"| {r['feedforward_limited_fraction'] * 100:.1f} % |")
    lines += ["", *_check_table(s["checks"])]
    return lines, [("fig6_02_cost", c) for c in s["checks"]]


# --- running, reporting ----------------------------------------------------------------------


def run_variant(scenario: Scenario, out: Path, offline: bool) -> tuple[dict[str, Series],
                                                                         dict[str, Any]]:
    """Run one scenario (DDS lockstep unless ``offline``), write its plots and pictures."""
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    if offline:
        run = run_offline(scenario)
        series, events, wall, runner = run.series, run.event_cycles, run.wall_time_s, "offline"
    else:
        result = run_scenario(scenario, out, "lockstep")
        series, events, wall = read_bag(result.bag), result.event_cycles, result.wall_time_s
        runner = "dds-lockstep"
    summary: dict[str, Any] = {
        "scenario": scenario.name, "runner": runner, "wall_time_s": round(wall, 1),
        "parameters": {"lwr_sim": dict(scenario.sim), "saip_controller":
                       dict(scenario.controller)},
        **run_summary(series, events)}
    plots = [p.name for p in standard_plots(series, events, out)]
    pictures = []
    if scenario.render_at and "contact_force_peak_t_s" in summary:
        world = world_of(scenario)
        path = render_instant(world, series, float(summary["contact_force_peak_t_s"]),
                              out / "scene_peak_contact.png")
        pictures.append(path.name)
    summary["files"] = {"bag": None if offline else "bag", "plots": plots,
                        "pictures": pictures}
    return series, summary


def run_experiment(experiment: Experiment, offline: bool) -> list[dict[str, Any]]:
    """All variants of one experiment, judged together; returns their summaries."""
    results: Results = {}
    summaries: dict[str, dict[str, Any]] = {}
    for variant in experiment.variants:
        scenario = load_scenario(SCENARIOS / f"{variant}.yaml")
        results[variant], summaries[variant] = run_variant(scenario, OUT / variant, offline)
    verdicts = experiment.judge(results)
    extra = experiment.plots(results, OUT / experiment.variants[-1]) if experiment.plots else []
    for variant, summary in summaries.items():
        summary["experiment"] = experiment.name
        summary["checks"] = verdicts.get(variant, [])
        if variant == experiment.variants[-1]:
            summary["files"]["plots"] += [p.name for p in extra]
        if variant.startswith("table6_1") or "collision" in variant:
            summary["contact"] = contact_figures(results[variant])
        (OUT / variant / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return list(summaries.values())


def write_report(out: Path) -> Path:
    """REPORT.md from every summary.json present: figures, tables, parameters, checks."""
    lines = ["# Chapter 6 reproduced: experiments of the SAIP controller", "",
             "Generated by `make experiments` (`saip_experiments.experiments`) from the runs' own "
             "data. Each variant ran through the real nodes over DDS in lockstep unless its "
             "runner says `offline` (the sweep). Checks are properties of the recorded data.",
             ""]
    all_checks: list[tuple[str, Check]] = []
    for experiment in EXPERIMENTS:
        present = [v for v in experiment.variants if (out / v / "summary.json").is_file()]
        if not present:
            continue
        lines += [f"## {experiment.thesis}", "", f"Reproduces: {experiment.behaviour}", ""]
        for variant in present:
            summary = json.loads((out / variant / "summary.json").read_text())
            params = summary["parameters"]["saip_controller"]
            lines += [f"### `{variant}` ({summary['runner']}, {summary['wall_time_s']} s wall)",
                      "", f"Controller parameters: `{json.dumps(params)}`", ""]
            if "contact" in summary:
                c = summary["contact"]
                lines += [f"Contact: peak force {c['force_peak_n']:.3g} N, energy "
                          f"{c['energy_j']:.3g} J, peak power {c['power_peak_w']:.3g} W", ""]
            lines += _check_table(summary["checks"])
            all_checks += [(variant, c) for c in summary["checks"]]
            lines += [f"![{p}]({variant}/{p})" for p in
                      summary["files"]["plots"] + summary["files"]["pictures"]] + [""]
        if experiment.name == "table6_1":
            lines += _table_6_1(out, present)
    sweep = out / "fig6_06_07" / "summary.json"
    if sweep.is_file():
        s = json.loads(sweep.read_text())
        lines += ["## Figs 6.6/6.7 performance/safety trade-off", "",
                  "Reproduces: the tracking error falls as E_max and P_max rise (safety costs "
                  f"performance). Offline sweep of `{s['base_scenario']}` "
                  f"({s['wall_time_s']} s wall).", "",
                  "| E_max [J] \\ P_max [W] | " + " | ".join(f"{p:g}" for p in s["p_max_w"])
                  + " |", "|---|" + "---|" * len(s["p_max_w"])]
        for e, row in zip(s["e_max_j"], s["mean_position_error_m"], strict=True):
            lines.append(f"| {e:g} | " + " | ".join(f"{v * 100:.2f} cm" for v in row) + " |")
        lines += ["", *_check_table(s["checks"]), "![tradeoff](fig6_06_07/fig6_06_07_tradeoff.png)",
                  ""]
        all_checks += [("fig6_06_07", c) for c in s["checks"]]
    cost_lines, cost_checks = _cost_section(out)
    lines += cost_lines
    all_checks += cost_checks
    passed = sum(c["passed"] for _, c in all_checks)
    lines[4:4] = [f"**{passed} of {len(all_checks)} checks passed.**", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _check_table(checks: list[Check]) -> list[str]:
    rows = ["| check | passed | value | limit |", "|---|---|---|---|"]
    rows += [f"| {c['name']} | {'yes' if c['passed'] else '**NO**'} | {c['value']:.4g} | "
             f"{c['limit']:.4g} |" for c in checks]
    return [*rows, ""]


def _table_6_1(out: Path, present: list[str]) -> list[str]:
    rows = ["#### Table 6.1 analogue", "",
            "| run | E_max [J] | P_max [W] | peak force [N] | energy [J] | peak power [W] |",
            "|---|---|---|---|---|---|"]
    for variant in present:
        s = json.loads((out / variant / "summary.json").read_text())
        p, c = s["parameters"]["saip_controller"], s["contact"]
        p = {**SCHEMA.as_ros_values(SaipParameters()), **p}
        limited = p["energy_limit_enabled"]
        rows.append(f"| {variant} | {p['e_max'] if limited else 'off'} | "
                    f"{p['p_max'] if limited else 'off'} | {c['force_peak_n']:.3g} | "
                    f"{c['energy_j']:.3g} | {c['power_peak_w']:.3g} |")
    rows += [f"| injury thresholds (3.11)/(3.12) | | | | {E_NECK_J:g} (neck) / {E_INFANT_J:g} "
             f"(infant) / {E_ADULT_J:g} (adult) | {HIP_NON_FRONTAL_W:g} / {HIP_FRONTAL_W:g} |",
             ""]
    return rows


def _own_domain() -> None:
    """Run in a ROS domain of our own unless one is set: the runs talk over DDS, and another
    run on this host in the same domain (a demo, a second checkout's experiments) would mix
    its joint states and setpoints into ours. Tests take 1-100, benchmarks 101-200."""
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(201 + os.getpid() % 31)
    apply_workspace_dds_defaults()
    print(f"experiments in ROS domain {os.environ['ROS_DOMAIN_ID']}")


def main(argv: Sequence[str] | None = None) -> int:
    """Exit 0 when every check of what ran passed, 1 when one failed, 2 for an unknown name."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="experiments or variants (default: all)")
    parser.add_argument("--offline", action="store_true", help="run every scenario offline")
    args = parser.parse_args(argv)
    wanted = set(args.names)
    known = {e.name for e in EXPERIMENTS} | {v for e in EXPERIMENTS for v in e.variants}
    unknown = wanted - known - set(OFFLINE_STUDIES)
    if unknown:
        parser.error(f"unknown experiment {', '.join(sorted(unknown))}; one of "
                     f"{', '.join([*(e.name for e in EXPERIMENTS), *OFFLINE_STUDIES])} or a "
                     "variant of one")
    _own_domain()
    started = time.monotonic()
    OUT.mkdir(parents=True, exist_ok=True)
    failed: list[str] = []
    for experiment in EXPERIMENTS:
        if not wanted or experiment.name in wanted or wanted & set(experiment.variants):
            t0 = time.monotonic()
            for summary in run_experiment(experiment, args.offline):
                failed += _report_checks(summary["scenario"], summary["checks"])
            print(f"{experiment.name} done in {time.monotonic() - t0:.0f} s")
    if not wanted or "fig6_06_07" in wanted:
        sweep = run_sweep(OUT / "fig6_06_07")
        failed += _report_checks("fig6_06_07", sweep["checks"])
        print(f"fig6_06_07 (offline sweep) done in {sweep['wall_time_s']} s")
    if not wanted or "fig6_02_cost" in wanted:
        cost = run_cost(OUT / "fig6_02_cost")
        failed += _report_checks("fig6_02_cost", cost["checks"])
        print(f"fig6_02_cost (offline) done in {cost['wall_time_s']} s")
    report = write_report(OUT)
    print(f"experiments finished in {time.monotonic() - started:.0f} s; {report}")
    if failed:
        print(f"experiments: {len(failed)} checks FAILED: {'; '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _report_checks(name: str, checks: list[Check]) -> list[str]:
    """Print how many of a run's checks passed; the failed ones, named by run."""
    failed = [c["name"] for c in checks if not c["passed"]]
    print(f"  {name}: {len(checks) - len(failed)}/{len(checks)} checks passed"
          + (f"; FAILED: {failed}" if failed else ""))
    return [f"{name}: {c}" for c in failed]


if __name__ == "__main__":
    raise SystemExit(main())
