"""What the end-to-end tests share: the installed executables, the running system, and the
checks every test makes on the torques that went out.

Each test starts the real node executables from install/ as separate processes in its own
isolated ROS domain (`rosproc`) and talks to them over DDS only (`saip_experiments.system`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from lwr_description import JOINT_NAMES, urdf_path
from saip_experiments.processes import installed_executable
from saip_experiments.system import Collector, SystemClient
from saip_msgs.msg import LinkStatus, SaipState, TorqueCommand
from support.rosproc import ProcessGroup, RosProcess, isolate_this_process

CONTROLLER = "/saip_controller"
SIM = "/lwr_sim"
EFFORT_LIMITS = np.array(pin.buildModelFromUrdf(str(urdf_path())).effortLimit)


# Lockstep runs flat out: a SCHED_FIFO controller would crowd out the recorder and the test.
# /diagnostics five times a second: a test that waits for a fresh report waits 0.2 s, not 1 s
LOCKSTEP_CONTROLLER = ("thread_priority:=0", "diagnostics_period:=0.2")


def ros_args(*overrides: str, remaps: Sequence[str] = ()) -> list[str]:
    """``--ros-args -p name:=value ... -r from:=to ...``."""
    args = ["--ros-args"]
    for item in overrides:
        args += ["-p", item]
    for item in remaps:
        args += ["-r", item]
    return args


@dataclass
class System:
    """The running simulator and controller and what the test sees of them."""

    procs: ProcessGroup
    client: SystemClient
    states: Collector  # ~/state of the controller
    joints: Collector  # joint_states of the simulator
    commands: Collector  # torque_command of the controller
    link: Collector  # ~/link_status of the simulator
    diagnostics: Collector  # /diagnostics
    controller_args: Sequence[str] = ()
    sim_args: Sequence[str] = ()
    sim_remaps: Sequence[str] = ()

    def start_controller(self) -> RosProcess:
        """Start (or restart) the controller process."""
        return self.procs.start("saip_controller", [installed_executable("saip_controller"),
                                                    *ros_args(*LOCKSTEP_CONTROLLER,
                                                              *self.controller_args)])

    def start_sim(self) -> RosProcess:
        """Start (or restart) the simulator process, lockstep unless overridden."""
        return self.procs.start("lwr_sim", [installed_executable("lwr_sim"), *ros_args(
            "clock_mode:=lockstep", "status_decimation:=1", *self.sim_args,
            remaps=self.sim_remaps)])


@contextmanager
def running_system(
    log_dir: Path, controller: Sequence[str] = (), sim: Sequence[str] = (),
    sim_remaps: Sequence[str] = (), start_controller: bool = True,
) -> Iterator[System]:
    """Simulator (lockstep) and controller running, every topic collected; all stopped after."""
    isolate_this_process()
    with ProcessGroup(log_dir) as procs, SystemClient() as client:
        system = System(
            procs, client,
            states=client.collect(SaipState, f"{CONTROLLER}/state"),
            joints=client.collect(JointState, "/joint_states"),
            commands=client.collect(TorqueCommand, "/torque_command"),
            link=client.collect(LinkStatus, f"{SIM}/link_status"),
            diagnostics=client.collect(DiagnosticArray, "/diagnostics"),
            controller_args=controller, sim_args=sim, sim_remaps=sim_remaps,
        )
        system.start_sim()
        if start_controller:
            system.start_controller()
            # each per-cycle topic heard, not just one: discovery can match one writer with
            # this client seconds after another (seen: ~/state from cycle 0 and no
            # /joint_states during a whole 2 s lockstep test, in 3 of 14 runs)
            for collector in (system.states, system.joints, system.commands):
                client.wait_for_messages(collector, 1, timeout_s=60.0)
        yield system


def settled(collector: Collector, quiet_s: float = 0.3) -> int:
    """Wait until no message arrived for quiet_s (what was in flight has landed)."""
    count = -1
    while count != len(collector):
        count = len(collector)
        time.sleep(quiet_s)
    return count


def xyz(pose: object) -> tuple[float, float, float]:
    """Position of a geometry_msgs/Pose."""
    p = pose.position  # type: ignore[attr-defined]
    return (p.x, p.y, p.z)


def quat(pose: object) -> tuple[float, float, float, float]:
    """Orientation (x, y, z, w) of a geometry_msgs/Pose."""
    o = pose.orientation  # type: ignore[attr-defined]
    return (o.x, o.y, o.z, o.w)


def assert_torques_safe(commands: Sequence[TorqueCommand]) -> None:
    """Whatever happened: every torque sent is finite and within its axis' URDF limit."""
    assert commands, "no torque command to check"
    for c in commands:
        assert list(c.name) == list(JOINT_NAMES)
    tau = np.array([c.effort for c in commands])
    assert np.all(np.isfinite(tau)), "a torque command held NaN or Inf"
    worst = np.abs(tau).max(axis=0)
    assert np.all(worst <= EFFORT_LIMITS + 1e-9), f"torque {worst} beyond limits {EFFORT_LIMITS}"


def diagnostic_values(msg: DiagnosticArray, part: str) -> tuple[int, str, dict[str, str]]:
    """Level, message and key/values of the controller's status named ``part``."""
    for status in msg.status:
        if status.name.endswith(f": {part}"):
            level = status.level if isinstance(status.level, int) else ord(status.level)
            return level, status.message, {kv.key: kv.value for kv in status.values}
    raise KeyError(f"no status {part!r} in {[s.name for s in msg.status]}")

