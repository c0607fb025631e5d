"""Read a run's bag back into numpy time series, and the figures every run reports.

Everything a summary or a plot says comes from the recorded bag, not from what the harness
saw live: the bag is the record of the run. Messages are read with `saip_experiments.bags` (the
``mcap`` reader, the bag's own definitions), flattened into arrays per field
(``tool_pose.position.x``, ``tank_energy`` as (N, 7)), and stamped with their header time in
seconds.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from saip_common.stamps import stamp_ns
from saip_experiments.bags import Bag
from saip_msgs.msg import LinkStatus

NS = 1e-9


@dataclass
class Series:
    """One topic: header times t [s] and one array per flattened field."""

    t: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __len__(self) -> int:
        return len(self.t)

    def at(self, t: float) -> int:
        """Index of the sample nearest to time t [s]."""
        return int(np.argmin(np.abs(self.t - t)))


def _flatten(msg: Any, prefix: str, out: dict[str, Any]) -> None:
    for f in dataclasses.fields(msg):
        value = getattr(msg, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            if f.name != "header":
                _flatten(value, f"{name}.", out)
        elif _numeric(value):
            out[name] = value


def _numeric(value: object) -> bool:
    """A number, a numpy array, or a list of numbers (rosbags gives bool[] as a list)."""
    if isinstance(value, int | float | bool | np.ndarray):
        return True
    return isinstance(value, list) and (not value or isinstance(value[0], int | float | bool))


def read_bag(bag: Path, topics: tuple[str, ...] | None = None) -> dict[str, Series]:
    """Every stamped topic of a bag as a `Series` (unstamped topics are skipped)."""
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    stamps: dict[str, list[int]] = defaultdict(list)
    reader = Bag(bag)
    for message in reader.messages(topics):
        msg = reader.decode(message)
        header = getattr(msg, "header", None)
        if header is None:
            continue
        flat: dict[str, Any] = {}
        _flatten(msg, "", flat)
        rows[message.topic].append(flat)
        stamps[message.topic].append(stamp_ns(header.stamp))
    series = {}
    for topic, items in rows.items():
        names = [k for k in items[0] if all(k in r for r in items)]
        fields = {}
        for k in names:
            try:
                fields[k] = np.asarray([r[k] for r in items], dtype=float)
            except ValueError:  # ragged arrays (variable length per message): leave them out
                continue
        series[topic] = Series(np.asarray(stamps[topic], dtype=float) * NS, fields)
    return series


def vector_norm(s: Series, prefix: str) -> np.ndarray:
    """|(x, y, z)| of a flattened vector field, e.g. ``wrench.force``."""
    return np.sqrt(sum(s[f"{prefix}.{axis}"] ** 2 for axis in "xyz"))


def in_command(mode: np.ndarray) -> np.ndarray:
    """Each link status' mode (`LinkStatus.mode`) is COMMAND: the arm is driven."""
    return mode == LinkStatus.MODE_COMMAND


def run_summary(series: dict[str, Series], event_cycles: list[tuple[str, int]] | None = None
                ) -> dict[str, Any]:
    """The figures every run reports: energy vs E_max, power vs P_max, contact, loop timing."""
    state = series["/saip_controller/state"]
    over_e = state["energy_total"] - state["e_max"]
    over_p = state["power_manipulator"] - state["p_max"]
    worst_e, worst_p = int(np.argmax(over_e)), int(np.argmax(over_p))
    out: dict[str, Any] = {
        "duration_s": float(state.t[-1] - state.t[0]),
        "energy_total_peak_j": float(state["energy_total"].max()),
        "energy_total_peak_over_e_max_j": float(over_e[worst_e]),
        "e_max_at_peak_j": float(state["e_max"][worst_e]),
        "power_manipulator_peak_w": float(state["power_manipulator"].max()),
        "power_peak_over_p_max_w": float(over_p[worst_p]),
        "p_max_at_peak_w": float(state["p_max"][worst_p]),
        "energy_limit_active_fraction": float(np.mean(state["stiffness_scale"] < 1.0)),
        "power_limit_active_fraction": float(np.mean(state["damping_scale"] > 1.0)),
        "torque_saturated_fraction": float(np.mean(np.any(state["torque_saturated"] > 0,
                                                          axis=1))),
        "tank_energy_min_j": [float(v) for v in state["tank_energy"].min(axis=0)],
        "tank_energy_final_j": [float(v) for v in state["tank_energy"][-1]],
        "compute_us": _percentiles(state["compute_time"] * 1e6),
    }
    phantom = series.get("/lwr_sim/phantom_wrench")
    contact = series.get("/lwr_sim/contact_status")
    if phantom is not None and contact is not None:
        force = vector_norm(phantom, "wrench.force")
        out["contact_force_peak_n"] = float(force.max())
        out["contact_force_peak_t_s"] = float(phantom.t[int(np.argmax(force))])
        out["phantom_energy_j"] = float(contact["phantom_energy"].max())
        out["phantom_power_peak_w"] = float(contact["phantom_power"].max())
    joints = series.get("/joint_states")
    if joints is not None and len(joints) > 1:
        out["state_rate_hz_sim"] = float((len(joints) - 1) / (joints.t[-1] - joints.t[0]))
    link = series.get("/lwr_sim/link_status")
    if link is not None and len(link):
        out["link"] = {
            "quality_last": int(link["quality"][-1]),
            "command_mode_fraction": float(np.mean(in_command(link["mode"]))),
            "latency_p50_us": float(np.median(link["latency_p50"]) * 1e6),
            "latency_p99_us_worst_window": float(link["latency_p99"].max() * 1e6),
            "latency_max_us": float(link["latency_max"].max() * 1e6),
            "total_misses": int(link["total_misses"][-1]),
        }
    if event_cycles:
        out["events"] = [{"label": label, "t_s": cycle * 1e-3} for label, cycle in event_cycles]
    return out


def _percentiles(values: np.ndarray) -> dict[str, float]:
    p50, p99, worst = np.percentile(values, [50, 99, 100])
    return {"p50": float(p50), "p99": float(p99), "max": float(worst)}
