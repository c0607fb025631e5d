"""The standard plots of a run, from its bag: energy vs E_max, power vs P_max, tanks, contact.

Each plot marks the scenario's events (setpoints, parameter changes) as vertical lines, so a
reader sees what changed when. matplotlib with the Agg backend: no display needed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from saip_experiments.analysis import Series, vector_norm

Events = list[tuple[str, int]]


def _mark_events(ax: plt.Axes, events: Events) -> None:
    for label, cycle in events:
        ax.axvline(cycle * 1e-3, color="0.5", linestyle=":", linewidth=1)
        ax.annotate(label, (cycle * 1e-3, 1.0), xycoords=("data", "axes fraction"),
                    rotation=90, va="top", ha="right", fontsize=7, color="0.3")


def _finish(fig: plt.Figure, axes: tuple[plt.Axes, ...], events: Events, path: Path) -> Path:
    """A time plot's common end: simulated time under the lowest panel, the events on each,
    then the file."""
    axes[-1].set_xlabel("simulated time [s]")
    for ax in axes:
        _mark_events(ax, events)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_energy(state: Series, events: Events, path: Path) -> Path:
    """E_tot, T_K and λV_Pi against the E_max in force (3.22)-(3.25), and λ."""
    fig, (ax, ax_l) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5),
                                   gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(state.t, state["energy_total"], label="E_tot = T_K + λV_Pi")
    ax.plot(state.t, state["energy_kinetic"], label="T_K", linewidth=0.8)
    ax.plot(state.t, state["energy_potential"], label="λ V_P_init", linewidth=0.8)
    ax.step(state.t, state["e_max"], where="post", color="k", linestyle="--", label="E_max")
    ax.set_ylabel("energy [J]")
    ax.legend(loc="upper right", fontsize=8)
    ax_l.plot(state.t, state["stiffness_scale"], color="C3")
    ax_l.set_ylabel("λ")
    return _finish(fig, (ax, ax_l), events, path)


def plot_power(state: Series, events: Events, path: Path) -> Path:
    """P_cm of the torque sent (after β, the limits, the tanks and the clamp) against P_max
    (3.26)-(3.29), and β."""
    fig, (ax, ax_b) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5),
                                   gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(state.t, state["power_manipulator"], label="P_cm")
    ax.step(state.t, state["p_max"], where="post", color="k", linestyle="--", label="P_max")
    ax.set_ylabel("power [W]")
    ax.legend(loc="upper right", fontsize=8)
    ax_b.plot(state.t, state["damping_scale"], color="C2")
    ax_b.set_ylabel("β")
    return _finish(fig, (ax, ax_b), events, path)


def plot_tanks(state: Series, events: Events, path: Path, epsilon: float | None = None
               ) -> Path:
    """H_i of the seven energy tanks."""
    fig, ax = plt.subplots(figsize=(8, 4))
    tanks = state["tank_energy"]
    for i in range(tanks.shape[1]):
        ax.plot(state.t, tanks[:, i], label=f"H_{i + 1}")
    if epsilon is not None:
        ax.axhline(epsilon, color="k", linestyle="--", linewidth=0.8, label="ε")
    ax.set_ylabel("tank energy [J]")
    ax.legend(ncol=4, fontsize=8)
    return _finish(fig, (ax,), events, path)


def plot_contact(phantom_wrench: Series, contact: Series, events: Events, path: Path) -> Path:
    """Contact force on the phantom and the energy transferred into it."""
    fig, (ax, ax_e) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    ax.plot(phantom_wrench.t, vector_norm(phantom_wrench, "wrench.force"))
    ax.set_ylabel("contact force [N]")
    ax_e.plot(contact.t, contact["phantom_energy"], color="C1")
    ax_e.set_ylabel("energy into phantom [J]")
    return _finish(fig, (ax, ax_e), events, path)


def standard_plots(series: dict[str, Series], events: Events, out_dir: Path) -> list[Path]:
    """Every standard plot the run's data allows, as PNG files in out_dir."""
    state = series["/saip_controller/state"]
    paths = [plot_energy(state, events, out_dir / "energy.png"),
             plot_power(state, events, out_dir / "power.png"),
             plot_tanks(state, events, out_dir / "tanks.png")]
    if "/lwr_sim/phantom_wrench" in series and "/lwr_sim/contact_status" in series:
        paths.append(plot_contact(series["/lwr_sim/phantom_wrench"],
                                  series["/lwr_sim/contact_status"], events,
                                  out_dir / "contact.png"))
    return paths
