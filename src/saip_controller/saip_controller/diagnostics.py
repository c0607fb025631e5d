"""What the controller node reports on /diagnostics, gathered cycle by cycle.

The node feeds every cycle's figures and every refused input into `LoopStatistics`; every
``diagnostics_period`` (`ReportParameters`, a second by default) `report` turns the window into
`diagnostic_msgs` statuses with OK/WARN/ERROR levels and starts a new window. Counters of
refused inputs are totals since start (nothing is forgotten); rates, latencies and limit
activity are per window.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from saip_common.percentiles import nearest_rank
from saip_common.schema import ParamType, Schema, param
from saip_controller.core import SaipOutput

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
WINDOW_CAPACITY = 20_000  # cycles kept per window: 20 s at 1 kHz, twice the longest period
# Setpoints faster than the 1 kHz loop overwrite each other unseen: worth a warning.
SETPOINT_FLOOD_HZ = 1000.0
# rmw's RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED (UINT64_MAX), as rclpy passes it on.
SEQUENCE_UNSUPPORTED = 2**64 - 1


@dataclass(frozen=True)
class ReportParameters:
    """A validated snapshot of the report's parameter (construction validates)."""

    diagnostics_period: float = param(
        1.0, ParamType.DOUBLE, "s", "Publish /diagnostics, the figures of the loop since the "
        "last report, this often (wall clock), as diagnostic_updater's period.",
        minimum=0.1, maximum=10.0, read_only=True)

    def __post_init__(self) -> None:
        REPORT_SCHEMA.check(self)


#: The schema: specs, validation, README table.
REPORT_SCHEMA: Schema[ReportParameters] = Schema(ReportParameters)


@dataclass
class LoopStatistics:
    """Per-window figures of the control loop; totals of refused inputs since start."""

    node_name: str
    compute_s: np.ndarray = field(default_factory=lambda: np.zeros(WINDOW_CAPACITY))
    cycles: int = 0
    min_stiffness_scale: float = 1.0
    min_feedforward_scale: float = 1.0
    max_damping_scale: float = 1.0
    min_power_scale: float = 1.0
    max_energy_total: float = 0.0
    max_power: float = -np.inf
    saturated_cycles: int = 0
    tank_energy: tuple[float, ...] = ()
    tank_depleted: tuple[bool, ...] = ()
    # E_max [J] and P_max [W] of the last step (the snapshot it applied), None before one.
    e_max: float | None = None
    p_max: float | None = None
    rejected: Counter[str] = field(default_factory=Counter)
    rejected_at_last_report: int = 0
    # Setpoints since start, counted by the setpoint callbacks (executor thread). Superseded:
    # published but overwritten in the subscription's queue before the controller read them,
    # from gaps in the publisher's sequence numbers (one publisher per topic assumed).
    setpoints: int = 0  # accepted
    setpoints_received: int = 0
    setpoints_superseded: int = 0
    setpoints_published_at_last_report: int = 0
    last_sequence: dict[str, int] = field(default_factory=dict)
    parameter_changes: int = 0  # accepted parameter set requests since start
    tank_refills: int = 0  # ~/reset_tanks calls since start (each adds energy: an operator's)
    state_restarts: int = 0  # joint-state sessions after the first (resumed or jumped stamps)

    def cycle(self, out: SaipOutput, compute_s: float) -> None:
        """Account one control cycle."""
        if self.cycles < WINDOW_CAPACITY:
            self.compute_s[self.cycles] = compute_s
        self.cycles += 1
        self.min_stiffness_scale = min(self.min_stiffness_scale, out.stiffness_scale)
        self.min_feedforward_scale = min(self.min_feedforward_scale, out.feedforward_scale)
        self.max_damping_scale = max(self.max_damping_scale, out.damping_scale)
        self.min_power_scale = min(self.min_power_scale, out.power_scale)
        self.max_energy_total = max(self.max_energy_total, out.energy_total)
        self.max_power = max(self.max_power, out.power_manipulator)
        self.saturated_cycles += bool(np.any(out.torque_saturated))
        self.tank_energy = tuple(out.tank_energy.tolist())
        self.tank_depleted = tuple(out.tank_depleted.tolist())
        self.e_max, self.p_max = out.e_max, out.p_max

    def setpoint_received(self, topic: str, sequence: int | None) -> None:
        """Count one setpoint message as it arrives, before it is checked.

        ``sequence``: the publisher's sequence number of the sample. The first sample of a
        topic, and any that is not above the last one (a new publisher), set the baseline;
        gaps after it were superseded unread. With several publishers on one topic the gaps
        mean nothing: one setpoint source per topic is assumed.
        """
        self.setpoints_received += 1
        if sequence is None or sequence >= SEQUENCE_UNSUPPORTED:
            return
        last = self.last_sequence.get(topic)
        if last is not None and sequence > last:
            self.setpoints_superseded += sequence - last - 1
        self.last_sequence[topic] = sequence

    def refuse(self, kind: str) -> None:
        """Count one refused input (state, setpoint or parameter change) by kind."""
        self.rejected[kind] += 1

    def report(
        self, window_s: float, state_age_s: float | None, state_timeout_s: float
    ) -> list[DiagnosticStatus]:
        """Statuses for this window (loop, safety, tanks, inputs); then start a new window."""
        statuses = [
            self._loop(window_s, state_age_s, state_timeout_s),
            self._safety(),
            self._tanks(),
            self._inputs(window_s),
        ]
        self.cycles = 0
        self.min_stiffness_scale, self.max_damping_scale = 1.0, 1.0
        self.min_feedforward_scale = 1.0
        self.min_power_scale = 1.0
        self.max_energy_total, self.max_power = 0.0, -np.inf
        self.saturated_cycles = 0
        self.rejected_at_last_report = sum(self.rejected.values())
        self.setpoints_published_at_last_report = self._setpoints_published()
        return statuses

    def _status(self, part: str, level: bytes, message: str, values: dict[str, object]
                ) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=level, name=f"{self.node_name}: {part}", message=message,
            hardware_id="kuka_lwr4plus",
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
        )

    def _loop(self, window_s: float, state_age_s: float | None, timeout_s: float
              ) -> DiagnosticStatus:
        rate = self.cycles / window_s if window_s > 0 else 0.0
        kept = self.compute_s[: min(self.cycles, WINDOW_CAPACITY)] * 1e6
        p50, p99, worst = nearest_rank(kept, (50, 99, 100)) if kept.size else (0.0,) * 3
        values = {"rate_hz": f"{rate:.1f}", "compute_p50_us": f"{p50:.1f}",
                  "compute_p99_us": f"{p99:.1f}", "compute_max_us": f"{worst:.1f}",
                  "state_age_s": "never" if state_age_s is None else f"{state_age_s:.4f}",
                  "state_restarts": self.state_restarts}
        if state_age_s is None:
            return self._status("control loop", WARN, "waiting for joint states", values)
        if state_age_s > timeout_s:
            return self._status("control loop", ERROR,
                                f"no joint state for {state_age_s:.3f} s: not commanding", values)
        return self._status("control loop", OK, f"{rate:.0f} Hz", values)

    def _safety(self) -> DiagnosticStatus:
        energy_limited = self.min_stiffness_scale < 1.0 or self.min_feedforward_scale < 1.0
        power_limited = self.max_damping_scale > 1.0 or self.min_power_scale < 1.0
        values = {"e_max_j": "none" if self.e_max is None else self.e_max,
                  "p_max_w": "none" if self.p_max is None else self.p_max,
                  "energy_total_max_j": f"{self.max_energy_total:.4f}",
                  "power_manipulator_max_w": f"{max(self.max_power, 0.0):.4f}",
                  "stiffness_scale_min": f"{self.min_stiffness_scale:.4f}",
                  "feedforward_scale_min": f"{self.min_feedforward_scale:.4f}",
                  "damping_scale_max": f"{self.max_damping_scale:.4f}",
                  "power_scale_min": f"{self.min_power_scale:.4f}",
                  "torque_saturated_cycles": self.saturated_cycles}
        active = [name for name, on in (("energy", energy_limited), ("power", power_limited),
                                        ("torque", self.saturated_cycles > 0)) if on]
        if active:
            return self._status("safety layer", WARN, f"limits active: {', '.join(active)}",
                                values)
        return self._status("safety layer", OK, "no limit active", values)

    def _tanks(self) -> DiagnosticStatus:
        values: dict[str, object] = {
            **{f"tank_{i + 1}_j": f"{h:.4f}" for i, h in enumerate(self.tank_energy)},
            "refills": self.tank_refills,
        }
        depleted = [i + 1 for i, d in enumerate(self.tank_depleted) if d]
        if depleted:
            return self._status("energy tanks", WARN, f"depleted: joints {depleted}", values)
        return self._status("energy tanks", OK, "all tanks above epsilon", values)

    def _setpoints_published(self) -> int:
        return self.setpoints_received + self.setpoints_superseded

    def _inputs(self, window_s: float) -> DiagnosticStatus:
        published = self._setpoints_published()
        rate = ((published - self.setpoints_published_at_last_report) / window_s
                if window_s > 0 else 0.0)
        values: dict[str, object] = {
            "setpoints_accepted": self.setpoints, "setpoints_received": self.setpoints_received,
            "setpoints_superseded": self.setpoints_superseded,
            "setpoint_rate_hz": f"{rate:.1f}", "parameter_changes": self.parameter_changes,
            **{f"refused_{kind}": n for kind, n in sorted(self.rejected.items())},
        }
        new = sum(self.rejected.values()) - self.rejected_at_last_report
        problems = [f"{new} inputs refused in the last window"] if new else []
        if rate > SETPOINT_FLOOD_HZ:
            problems.append(f"setpoints published at {rate:.0f} Hz, faster than the control "
                            f"loop: only the newest is used ({self.setpoints_superseded} "
                            "superseded unread)")
        if problems:
            return self._status("inputs", WARN, "; ".join(problems), values)
        return self._status("inputs", OK, "no input refused in the last window", values)
