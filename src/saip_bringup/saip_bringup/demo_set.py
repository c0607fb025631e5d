"""What `make demo` starts, as data: each node's parameters and the recorded topics.

The launch files (``launch/*.launch.py``) and the README's commands without ``launch_ros``
both come from here, so they start the nodes exactly as ``saip_experiments.demo`` does in
real time (``saip_experiments.runner.loop_args``; test/test_bringup.py checks that they agree):
the scenario's ``sim:`` and ``controller:`` parameters (config/demo.yaml by default), the
real-time clock, and each loop end on its own CPU unless the scenario places it; over one of
the `LINKS`. The scenario's timed events are not played: that is the demo driver's job
(``ros2 run saip_experiments demo``), or yours by hand. No rclpy: PyYAML, and ament_index for
the installed share directory.
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from ament_index_python.packages import get_package_share_directory

if TYPE_CHECKING:
    from collections.abc import Mapping

#: The CPUs of the loop ends in real time, as ``make bench`` measured best (the runner, the
#: bench and the launch files; saip_experiments.processes has the recorder's).
SIM_CPU, CONTROLLER_CPU = 0, 1
#: The loop's links, as ``make demo LINK=...`` names them: ROS topics; the simulator playing the
#: KRC of FRI 1.0 over UDP to ``lwr_fri``; the same datagrams answered by the controller itself
#: (its ``link:=fri_udp``). Over UDP the nodes meet at FRI's default ports (49938 on this host).
LINKS = ("dds", "fri_udp", "fri_udp_direct")
#: What a scenario records when it does not say (also saip_experiments.scenario.DEFAULT_TOPICS).
RECORDED_TOPICS = (
    "/joint_states",
    "/torque_command",
    "/saip_controller/state",
    "/lwr_sim/link_status",
    "/lwr_sim/contact_wrench",
    "/lwr_sim/phantom_wrench",
    "/lwr_sim/contact_status",
    "/lwr_sim/tool_pose",
    "/diagnostics",
)


#: The variable that names Fast DDS' XML profile file (read at each participant's creation).
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"


def installed_share() -> Path:
    """share/saip_bringup of the sourced install: its config/ holds the installed copy of the
    repository's config/ (scenarios, parameter files, the Fast DDS profile)."""
    return Path(get_package_share_directory("saip_bringup"))


def fastdds_profile(environ: Mapping[str, str], root: Path) -> str:
    """The Fast DDS profile the node set runs with: the caller's, else ``root``'s
    config/fastdds.xml (a shared-memory transport sized for a stalled reader; env.sh sets the
    same)."""
    return environ.get(PROFILES_VARIABLE) or str(root / "config" / "fastdds.xml")


class DemoSetError(ValueError):
    """The scenario file cannot give the node set (missing, not YAML, wrong shape)."""


@dataclass(frozen=True)
class DemoSet:
    """Parameters of lwr_sim and saip_controller by name, the topics to record, and the
    parameters of lwr_fri when it is the remote side (link ``fri_udp``; else None)."""

    sim: dict[str, Any]
    controller: dict[str, Any]
    topics: tuple[str, ...]
    remote: dict[str, Any] | None = None


def _mapping(scenario: Path, raw: object, key: str) -> dict[str, Any]:
    value = raw.get(key) if isinstance(raw, dict) else None
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise DemoSetError(f"{scenario}: '{key}' must be a mapping of parameters")
    return dict(value)


def resolve_files(params: dict[str, Any], scenario: Path) -> dict[str, Any]:
    """Relative ``*_file`` parameters of ``scenario`` are relative to the file's directory (so
    a scenario names the same files from the repository, from the installed share directory
    or from anywhere), not to the caller's working directory."""
    return {name: os.path.normpath(scenario.parent / value) if name.endswith("_file")
            and isinstance(value, str) and value and not Path(value).is_absolute() else value
            for name, value in params.items()}


def demo_set(scenario: Path, link: str = "dds") -> DemoSet:
    """The node set of ``scenario`` (a scenario file, `saip_experiments.scenario`'s format) in
    real time over ``link`` (`LINKS`); its relative file parameters are relative to it.

    Raises:
        DemoSetError: the file is missing or not a scenario mapping, or the link is unknown.
    """
    if link not in LINKS:
        raise DemoSetError(f"link {link!r}: one of {', '.join(LINKS)}")
    try:
        raw = yaml.safe_load(scenario.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise DemoSetError(f"{scenario}: {exc}") from exc
    sim = _mapping(scenario, raw, "sim")
    controller = _mapping(scenario, raw, "controller")
    sim["clock_mode"] = "realtime"  # the demo's default; lockstep needs its driver
    sim.setdefault("cpu_affinity", SIM_CPU)
    controller.setdefault("cpu_affinity", CONTROLLER_CPU)
    # lwr_sim is the run's clock: the controller stamps /diagnostics on it, as in every run
    # of the harness (one clock per run)
    controller["use_sim_time"] = True
    remote = None
    if link != "dds":  # the simulator as the KRC, to the default remote port on this host
        sim["link"] = "fri_udp"
    if link == "fri_udp_direct":
        controller["link"] = "fri_udp"
    elif link == "fri_udp":  # a third process in the cycle: on the controller's CPU
        remote = {"cpu_affinity": controller["cpu_affinity"]}
    record = raw.get("record") if isinstance(raw, dict) else None
    return DemoSet(sim=resolve_files(sim, scenario),
                   controller=resolve_files(controller, scenario),
                   topics=tuple(record) if record else RECORDED_TOPICS, remote=remote)


def _ros_args(params: dict[str, Any]) -> list[str]:
    args = ["--ros-args"]
    for name, value in params.items():
        text = yaml.safe_dump(value, default_flow_style=True).removesuffix("...\n").strip()
        args += ["-p", f"{name}:={text}"]
    return args


def commands(nodes: DemoSet, bag: str = "out/mybag") -> list[str]:
    """The same set as shell commands, one process each, for a system without launch_ros: the
    remote side first (lwr_fri, when it is one), then the simulator, the controller, the bag."""
    remote = ([] if nodes.remote is None else
              [["ros2", "run", "lwr_fri", "lwr_fri", *_ros_args(nodes.remote)]])
    lines = [*remote,
             ["ros2", "run", "lwr_sim", "lwr_sim", *_ros_args(nodes.sim)],
             ["ros2", "run", "saip_controller", "saip_controller", *_ros_args(nodes.controller)],
             ["ros2", "bag", "record", "-s", "mcap", "--use-sim-time", "-o", bag,
              *nodes.topics]]
    return [shlex.join(line) for line in lines]
