"""``make bench``: the 1 kHz loop on this machine, beside its floor and the naive baseline.

Runs one after the other, each in its own processes and ROS domain:

1. the system: ``lwr_sim`` (realtime clock), ``saip_controller`` and ``saip_tools record`` as
   separate processes, the arm following a slow circle of pose setpoints, over the link of
   ``--link``: ``dds`` (the topics), ``fri_udp`` (lwr_sim plays the KRC of FRI 1.0 over UDP to
   ``lwr_fri`` on the controller's CPU, which talks to the controller over the topics), or
   ``fri_udp_direct`` (the controller answers the datagrams itself, ``link:=fri_udp``); with
   several links (an FRI link always has dds beside it), one system run each, the first one's
   figures at the top level and each other's under its name (its files in ``--out``/<link>);
   latency, period and the command-mode share come from the simulator's own record of every
   cycle (``loop_record_file``), the controller's compute time from ``~/state.compute_time`` in
   the bag, which is also checked for lost messages (``bag``: contiguous states, a command and
   a ``~/state`` for each answered one);
2. ``floor``: the best loop this machine gives processes of the link's shape, in the same
   placement, with none of the project's work (`run_floor`): for ``dds`` the raw,
   hot-wait-set rclpy ping-pong; its round trips replayed through the FRI link; with several
   links, each system run beside its own;
3. ``inprocess``: world + SAIP step in one process, no middleware;
4. ``baseline``: the naive rclpy ping/pong loop (tools.bench_loops);
5. ``offline``: the demo scenario through the offline runner (`saip_experiments.offline`, what the
   experiments' sweeps use): simulated seconds per wall second, the median of five runs after
   a first (as a sweep's scenarios run), their best and worst, and the first's (which also
   loads the compiled step);
6. ``by_hand``: the README's "Running the nodes by hand", both nodes started at once from their
   parameter files, nothing else: when the link first enters COMMAND after the start, and how
   often it falls back to MONITOR (issue #12: within 2 s, then held). The system run above
   starts the controller and the recorder before the simulator, so it would not show a stall
   of the first seconds.

CPU share, CPU per cycle and RSS of every process are sampled from /proc once a second. The loop
ends apply their own real-time parameters (``thread_priority`` 50 unless ``--no-rt``,
``cpu_affinity`` from ``--loop-cpus``); the recorder runs under SCHED_FIFO 40. Writes
``loop.json`` and ``loop.png`` to ``--out`` (default out/bench); ``met`` says which targets of
issue #12 the run met. Prints figures; asserts nothing.

Usage: ``python -m tools.bench [--duration 60] [--link dds fri_udp] [--loop-cpus SIM CTL]
[--no-rt] ...``
(``--help`` lists every option).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lwr_description import JOINT_NAMES, urdf_path
from lwr_sim.fri import FriLink, Mode
from lwr_sim.loop_record import LoopRecord
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import read_joint_limits
from saip_bringup.demo_set import CONTROLLER_CPU, SIM_CPU
from saip_common.cdr import header_stamp_ns
from saip_experiments.bags import Bag
from saip_experiments.offline import run_offline
from saip_experiments.processes import (
    RECORDER_RT_PRIORITY,
    RT_PRIORITY,
    ProcessGroup,
    RosProcess,
    clean_stale_shared_memory,
    installed_executable,
    rt_permitted,
    rt_prefix,
)
from saip_experiments.runner import (
    LINKS,
    LOOP_TOPICS,
    direct_args,
    free_udp_ports,
    krc_args,
    recorder_node,
)
from saip_experiments.scenario import load_scenario
from saip_experiments.system import SystemClient
from saip_msgs.msg import SaipState

ROOT = Path(__file__).resolve().parents[1]
CIRCLE_RADIUS_M = 0.05
CIRCLE_PERIOD_S = 10.0
SETPOINT_PERIOD_S = 0.1
# The targets of the real-time loop (issue #12): absolute, and relative to the floor run in
# the same bench; the CPU of the three processes together, in % of one CPU. And the offline
# runner's speed (issue #14): simulated seconds per wall second on the demo scenario.
TARGETS = {"command_mode_fraction": 0.999, "state_rate_hz": 999.5, "late_fraction": 0.002,
           "latency_p50_us": 250.0, "latency_p99_us": 700.0, "floor_ratio": 2.5,
           "cpu_percent_total": 100.0, "rss_growth_mb": 5.0,
           "by_hand_command_after_start_s": 2.0, "by_hand_drops": 0,
           "offline_real_time_factor": 10.0}
CLK_TCK = os.sysconf("SC_CLK_TCK")
CYCLE_NS = 1_000_000
OFFLINE_RUNS = 5  # after the first (`run_offline_demo`)


def cpu_and_rss(pid: int) -> tuple[float, float]:
    """User + system CPU time [s] of a process (all its threads) and its RSS [MB], from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    cpu_s = (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime + stime
    rss_mb = int(fields[21]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    return cpu_s, rss_mb


class ProcStats:
    """CPU share [%] and RSS [MB] of processes (each with its whole session), once a second."""

    def __init__(self, processes: dict[str, RosProcess]) -> None:
        self._processes = processes
        self.samples: dict[str, list[tuple[float, float, float]]] = {n: [] for n in processes}

    @staticmethod
    def _session(leader: int) -> list[int]:
        pids = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(fields[3]) == leader:  # field 6, session id
                    pids.append(int(entry.name))
        return pids

    def sample(self) -> None:
        """One sample of every process still running."""
        now = time.monotonic()
        for name, process in self._processes.items():
            cpu = rss = 0.0
            for pid in self._session(process.pid):
                try:
                    c, r = cpu_and_rss(pid)
                except OSError:
                    continue
                cpu, rss = cpu + c, rss + r
            if cpu and rss:  # an exiting process has released its memory: no sample
                self.samples[name].append((now, cpu, rss))

    def summary(self, name: str, cycle_rate_hz: float) -> dict[str, float]:
        """CPU share over the samples, and per cycle at ``cycle_rate_hz``; RSS at the end and
        its growth from the first sample."""
        s = self.samples[name]
        if len(s) < 2:
            return {"cpu_percent": math.nan, "cpu_us_per_cycle": math.nan, "rss_mb": math.nan,
                    "rss_growth_mb": math.nan}
        # Growth from 10 % into the run: start-up allocations are not growth.
        first = s[len(s) // 10]
        cpu_share = (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0])
        return {"cpu_percent": 100.0 * cpu_share,
                "cpu_us_per_cycle": 1e6 * cpu_share / cycle_rate_hz if cycle_rate_hz else math.nan,
                "rss_mb": s[-1][2], "rss_growth_mb": s[-1][2] - first[2]}


def ros_env(domain: int) -> dict[str, str]:
    """An isolated ROS domain on this host for one run."""
    return {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "PYTHONUNBUFFERED": "1",
            "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH"))
                                          if p)}


def drive(client: SystemClient, until: float, stats: ProcStats) -> None:
    """Send a slow circle of pose setpoints around the start pose; sample /proc meanwhile."""
    start = client.first_message(SaipState, "/saip_controller/state", 60.0).tool_pose
    centre = (start.position.x, start.position.y, start.position.z)
    quat = (start.orientation.x, start.orientation.y, start.orientation.z, start.orientation.w)
    t0 = last_sample = time.monotonic()
    while (now := time.monotonic()) < until:
        phase = 2.0 * math.pi * (now - t0) / CIRCLE_PERIOD_S
        client.send_pose((centre[0], centre[1] + CIRCLE_RADIUS_M * math.sin(phase),
                          centre[2] + CIRCLE_RADIUS_M * (math.cos(phase) - 1.0)), quat)
        if now - last_sample >= 1.0:
            stats.sample()
            last_sample = now
        time.sleep(SETPOINT_PERIOD_S)


def read_bag(bag: Path) -> tuple[np.ndarray, dict[str, object]]:
    """``compute_time`` [µs] of every ``~/state``, and what the bag lost: the simulator's
    states must be contiguous (one per 1 ms cycle), and every state the controller answered
    must have both its command and its ``~/state`` recorded."""
    compute, stamps = [], {topic: [] for topic in LOOP_TOPICS}
    reader = Bag(bag)
    for message in reader.messages(LOOP_TOPICS):
        stamps[message.topic].append(header_stamp_ns(message.data))
        if message.topic == "/saip_controller/state":
            compute.append(reader.decode(message).compute_time)
    states, commands, saip = (np.unique(stamps[t]) for t in LOOP_TOPICS)
    if not (states.size and commands.size and saip.size):
        raise RuntimeError(f"{bag}: a loop topic was not recorded: "
                           f"{ {t: len(v) for t, v in stamps.items()} }")
    expected = (states[-1] - states[0]) // CYCLE_NS + 1
    # Each topic's subscription starts and ends at its own moment: compare where all three ran.
    first, last = max(commands[0], saip[0]), min(commands[-1], saip[-1])
    commands = commands[(commands >= first) & (commands <= last)]
    saip = saip[(saip >= first) & (saip <= last)]
    completeness = {
        "messages": {t: len(v) for t, v in stamps.items()},
        "joint_states_missing": int(expected - states.size),
        "commands_without_state": int(np.setdiff1d(commands, saip).size),
        "states_without_command": int(np.setdiff1d(saip, commands).size),
    }
    return np.asarray(compute) * 1e6, completeness


def loop_args(rt: bool, cpu: int, extra: list[str]) -> list[str]:
    """The loop ends' own real-time parameters (`saip_common.realtime`): no chrt, no taskset;
    ``extra`` parameters (name:=value) for both."""
    return ["-p", f"thread_priority:={RT_PRIORITY if rt else 0}", "-p", f"cpu_affinity:={cpu}",
            *(arg for item in extra for arg in ("-p", item))]


def run_system(out: Path, duration_s: float, rt: bool, record_all: bool,
               loop_cpus: tuple[int, int], recorder_cpu: int | None,
               node_params: list[str], sim_params: list[str],
               controller_params: list[str], link: str = "dds",
               remote_cpu: int | None = None) -> dict[str, object]:
    """The loop's processes over ``link`` for duration_s; figures from the sim's record and
    the bag. ``remote_cpu``: lwr_fri's (link fri_udp; None: the controller's)."""
    (out / "logs").mkdir(parents=True, exist_ok=True)
    record_file, bag = out / "sim_record.json", out / "bag"
    shutil.rmtree(bag, ignore_errors=True)
    record_file.unlink(missing_ok=True)
    env = ros_env(101 + os.getpid() % 100)
    os.environ.update(env)
    topics = ["-a"] if record_all else list(LOOP_TOPICS)
    with ProcessGroup(out / "logs", os.environ) as procs, SystemClient("bench_driver") as client:
        sim_cpu, controller_cpu = loop_cpus
        if remote_cpu is None:
            remote_cpu = controller_cpu
        sim_link: list[str] = []
        remote = None
        if link == "fri_udp":  # the remote side listening before the simulator sends
            remote_port, krc_port = free_udp_ports(2)
            sim_link = krc_args(remote_port, krc_port)
            remote = procs.start("lwr_fri", [installed_executable("lwr_fri"), "--ros-args",
                                             "-p", f"listen_port:={remote_port}",
                                             "-p", f"krc_port:={krc_port}",
                                             *loop_args(rt, remote_cpu, [])])
            # its socket is bound before it creates its publishers (lwr_fri.fri_node)
            client.wait_for_publisher("/joint_states", "lwr_fri", 60.0, remote)
        direct: list[str] = []
        if link == "fri_udp_direct":  # the controller is the remote side itself
            remote_port, krc_port = free_udp_ports(2)
            sim_link, direct = krc_args(remote_port, krc_port), direct_args(remote_port,
                                                                            krc_port)
        controller = procs.start("saip_controller", [installed_executable("saip_controller"),
                                                     "--ros-args",
                                                     *loop_args(rt, controller_cpu,
                                                                [*node_params,
                                                                 *controller_params]),
                                                     *direct])
        if direct:  # its socket is bound before it creates the joint_states publisher
            client.wait_for_publisher("/joint_states", "saip_controller", 60.0, controller)
        recorder = procs.start("recorder", [*rt_prefix(recorder_cpu, rt, RECORDER_RT_PRIORITY),
                                            installed_executable("saip_tools", "record"),
                                            "-o", str(bag), *topics])
        for topic in ("/torque_command", "/saip_controller/state"):  # the controller's: the
            # recorder subscribes now, not in the loop's first seconds
            client.wait_for_subscription(topic, recorder_node(recorder), 60.0)
        sim = procs.start("lwr_sim", [installed_executable("lwr_sim"), "--ros-args",
                                      "-p", f"loop_record_file:={record_file}",
                                      *loop_args(rt, sim_cpu, [*node_params, *sim_params]),
                                      *sim_link])
        stats = ProcStats({"lwr_sim": sim, "saip_controller": controller,
                           "recorder": recorder, **({"lwr_fri": remote} if remote else {})})
        drive(client, time.monotonic() + duration_s, stats)
        sim.stop()  # first, so every state it sent had its chance to be answered
    record = json.loads(record_file.read_text())
    compute, completeness = read_bag(bag)
    lat, per = record["latency"], record["period"]
    cycles = record["cycles"]
    result: dict[str, object] = {
        "state_rate_hz": cycles / record["wall_s"],
        "command_rate_hz": lat["n"] / record["wall_s"],
        "latency_us": {"p50": lat["p50_us"], "p99": lat["p99_us"], "p999": lat["p999_us"],
                       "max": lat["max_us"]},
        "late_fraction": record["total_misses"] / cycles,
        "compute_us": {"p50": float(np.percentile(compute, 50)),
                       "p99": float(np.percentile(compute, 99))},
        "period_us": {"p50": per["p50_us"], "p99": per["p99_us"], "p999": per["p999_us"],
                      "max": per["max_us"]},
        "link_kind": link,
        "cycles": cycles, "wall_s": record["wall_s"], "link": {
            k: record[k] for k in ("answered", "total_misses", "late", "mode")},
        "reached_command_mode": record["first_command_after_s"] is not None,
        "first_command_after_s": record["first_command_after_s"],
        "command_mode_fraction": record["command_mode_fraction"],
        "processes": {name: stats.summary(name, cycles / record["wall_s"])
                      for name in stats.samples},
        "scheduling": {"sim_cpu": sim_cpu, "controller_cpu": controller_cpu,
                       "recorder_cpu": recorder_cpu, "lwr_fri_cpu": remote_cpu if remote
                       else None, "loop_priority": RT_PRIORITY if rt else 0,
                       "recorder_priority": RECORDER_RT_PRIORITY if rt else 0},
        "node_params": {"both": node_params, "lwr_sim": sim_params,
                        "saip_controller": controller_params},
        "recorded": "all topics" if record_all else topics,
        "bag": completeness,
    }
    result["cpu_percent_total"] = sum(p["cpu_percent"] for p in result["processes"].values())
    return result


def run_by_hand(out: Path, duration_s: float) -> dict[str, object]:
    """Both nodes as the README starts them by hand (their parameter files, the controller on
    the simulator's clock), at once, for duration_s. When the link first entered COMMAND comes
    from the simulator's record, on the monotonic clock both processes share, so no observer's
    discovery delays it; drops are the link's faults (COMMAND -> MONITOR) after its first
    answer."""
    out = out / "by_hand"
    (out / "logs").mkdir(parents=True, exist_ok=True)
    record_file = out / "sim_record.json"
    record_file.unlink(missing_ok=True)
    os.environ.update(ros_env(101 + (os.getpid() + 50) % 100))
    with ProcessGroup(out / "logs", os.environ) as procs:
        started = time.monotonic()
        sim = procs.start("lwr_sim", [installed_executable("lwr_sim"), "--ros-args",
                                      "--params-file", str(ROOT / "config" / "lwr_sim.yaml"),
                                      "-p", f"loop_record_file:={record_file}"])
        procs.start("saip_controller", [installed_executable("saip_controller"), "--ros-args",
                                        "--params-file",
                                        str(ROOT / "config" / "saip_controller.yaml"),
                                        "-p", "use_sim_time:=true"])
        time.sleep(duration_s)
        sim.stop()
    record = json.loads(record_file.read_text())
    entered = record["first_command_clock_s"]
    return {"duration_s": duration_s,
            "command_after_start_s": None if entered is None else entered - started,
            "drops": record["faults"],
            "command_mode_fraction": record["command_mode_fraction"],
            "late_fraction": record["total_misses"] / record["cycles"]}


def run_floor(out: Path, duration_s: float, rt: bool, cpus: tuple[int, int], link: str = "dds",
              remote_cpu: int | None = None) -> dict[str, object]:
    """The floor of ``link``'s shape, placed as its system run: for ``dds`` the raw,
    hot-wait-set ping-pong of two rclpy processes; for ``fri_udp`` a UDP pinger in the KRC's
    place, a bare UDP <-> DDS relay in lwr_fri's (``remote_cpu``, default the controller's)
    and the echo in the controller's; for ``fri_udp_direct`` the pinger and a UDP echo in the
    controller's place (`tools.bench_loops`). Its round trips are replayed through the FRI
    link."""
    path = out / f"floor_{link}.json"
    path.unlink(missing_ok=True)
    env = {**os.environ, **ros_env(1 + (os.getpid() + 30) % 100 + 100)}
    sim_cpu, controller_cpu = cpus
    port = free_udp_ports(1)[0]
    roles = {"dds": (("floor_echo", controller_cpu), ("floor_ping", sim_cpu)),
             "fri_udp": (("floor_echo", controller_cpu),
                         ("floor_relay", controller_cpu if remote_cpu is None else remote_cpu),
                         ("floor_krc", sim_cpu)),
             "fri_udp_direct": (("floor_udp_echo", controller_cpu), ("floor_krc", sim_cpu))}
    timer = roles[link][-1][0]
    with ProcessGroup(out / "logs", env) as procs:
        children = {role: procs.start(role, [
            sys.executable, "-m", "tools.bench_loops", role, "--duration", str(duration_s),
            "--cpu", str(cpu), "--priority", str(RT_PRIORITY if rt else 0), "--port", str(port),
            *(["--out", str(path)] if role == timer else [])])
            for role, cpu in roles[link]}
        stats = ProcStats(children)
        while children[timer].running():
            stats.sample()
            time.sleep(1.0)
    result = json.loads(path.read_text())
    result["processes"] = {name: stats.summary(name, result["state_rate_hz"])
                           for name in stats.samples}
    result["fri"] = fri_replay(result.pop("round_trips_us"))
    return result


def fri_replay(round_trips_us: list[float | None]) -> dict[str, object]:
    """What lwr_sim's FRI link (default parameters) would make of a loop with these round
    trips: how long the floor itself would hold command mode on this machine. An answer
    within the cycle is in time; a later one is a miss, and its latency still counts in the
    quality window when it arrives (as lwr_sim books it)."""
    params = SimParameters()
    link = FriLink(params, read_joint_limits(urdf_path(), JOINT_NAMES))
    cycle_s, zeros = params.cycle_time, np.zeros(len(JOINT_NAMES))
    pending: list[tuple[int, int, float]] = []  # (cycle it arrives in, its stamp, latency)
    record = LoopRecord(cycle_s)
    for k, rtt_us in enumerate(round_trips_us):
        t = k * cycle_s
        for arrival, stamp, latency in [p for p in pending if p[0] == k]:
            link.on_command(stamp, zeros, stamp * cycle_s + latency)
            pending.remove((arrival, stamp, latency))
        decision = link.tick(t)
        record.cycle_closed(decision.mode is Mode.COMMAND, t)
        link.state_sent(k, t)
        if rtt_us is not None:
            latency = rtt_us * 1e-6
            if latency < cycle_s:
                link.on_command(k, zeros, t + latency)
            else:
                pending.append((k + int(latency / cycle_s), k, latency))
    return {"command_mode_fraction": record.command_mode_fraction,
            "first_command_after_s": record.first_command_s, "faults": link.status().faults}


def run_inprocess(out: Path, duration_s: float, rt: bool) -> dict[str, object]:
    """The floor, in a child process (its /proc figures are its own)."""
    path = out / "inprocess.json"
    with ProcessGroup(out / "logs") as procs:
        child = procs.start("inprocess", [*rt_prefix(0, rt), sys.executable, "-m",
                                          "tools.bench_loops", "inprocess", "--out",
                                          str(path), "--duration", str(duration_s)])
        stats = ProcStats({"inprocess": child})
        while child.running():
            stats.sample()
            time.sleep(1.0)
    result = json.loads(path.read_text())
    result.update(stats.summary("inprocess", result["state_rate_hz"]))
    return result


def run_baseline(out: Path, duration_s: float) -> dict[str, object]:
    """The naive rclpy loop (default scheduling, as first measured)."""
    path = out / "baseline.json"
    path.unlink(missing_ok=True)
    env = ros_env(1 + (os.getpid() + 50) % 100 + 100)
    with ProcessGroup(out / "logs", {**os.environ, **env}) as procs:
        pong = procs.start("pong", [sys.executable, "-m", "tools.bench_loops", "pong"])
        ping = procs.start("ping", [sys.executable, "-m", "tools.bench_loops", "ping",
                                    "--out", str(path)])
        stats = ProcStats({"ping": ping, "pong": pong})
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            stats.sample()
            time.sleep(1.0)
        ping.stop()
    result = json.loads(path.read_text())
    result["processes"] = {name: stats.summary(name, result["state_rate_hz"])
                           for name in stats.samples}
    result.update(result["processes"]["ping"])
    return result


def run_offline_demo(runs: int = OFFLINE_RUNS) -> dict[str, object]:
    """The demo scenario offline, in this process: a first run, which also loads the compiled
    step and warms the caches, then ``runs`` more, as a sweep's scenarios run. Their median is
    the figure: this VM's speed swings by tens of percent within a minute (the same tree gave
    5.8-9.2x in one session), and the median of several runs moves less than any one."""
    scenario = load_scenario(ROOT / "config" / "demo.yaml")
    first, *warm = (run_offline(scenario, on_progress=lambda _: None).wall_time_s
                    for _ in range(1 + runs))
    median = statistics.median(warm)
    return {"scenario": "config/demo.yaml", "simulated_s": scenario.duration,
            "runs": runs, "wall_s": median, "real_time_factor": scenario.duration / median,
            "best_real_time_factor": scenario.duration / min(warm),
            "worst_real_time_factor": scenario.duration / max(warm),
            "first_run_wall_s": first,
            "first_run_real_time_factor": scenario.duration / first}


def plot(out: Path) -> None:
    """Latency histogram and period jitter over time, from the simulator's record."""
    record = json.loads((out / "sim_record.json").read_text())
    fig, (ax_lat, ax_jit) = plt.subplots(2, 1, figsize=(9, 7))
    for key, label in (("latency", "command latency"), ("period", "state period")):
        bins = record[key]["bins"]
        x = np.array([int(k) for k in bins]) * record[key]["bin_us"]
        ax_lat.bar(x, list(bins.values()), width=record[key]["bin_us"], label=label, alpha=0.6)
    ax_lat.axvline(1000.0, color="k", ls="--", lw=0.8, label="1 ms deadline")
    ax_lat.set(yscale="log", xlabel="µs", ylabel="cycles", xlim=(0, 2500),
               title="lwr_sim: latency of every command, period of every state")
    ax_lat.legend()
    s = record["seconds"]
    ax_jit.plot(s["t_s"], s["period_jitter_max_us"], label="max |period - 1 ms|")
    ax_jit.plot(s["t_s"], s["latency_max_us"], label="max latency")
    ax_jit.set(yscale="log", xlabel="run time [s]", ylabel="µs (per second)",
               title="worst of each second")
    ax_jit.legend()
    fig.tight_layout()
    fig.savefig(out / "loop.png", dpi=110)
    plt.close(fig)


def verdict(result: dict) -> dict[str, bool]:
    """Which targets this run met (the floor's, the by-hand start's and the offline runner's
    only when they ran beside it)."""
    t, lat = TARGETS, result["latency_us"]
    met = {
        "reached_command_mode": bool(result["reached_command_mode"]),
        "command_mode_fraction": (result["command_mode_fraction"] or 0.0)
        >= t["command_mode_fraction"],
        "state_rate_hz": result["state_rate_hz"] >= t["state_rate_hz"],
        "late_fraction": result["late_fraction"] <= t["late_fraction"],
        "latency_p50": lat["p50"] <= t["latency_p50_us"],
        "latency_p99": lat["p99"] <= t["latency_p99_us"],
        "cpu_percent_total": result["cpu_percent_total"] <= t["cpu_percent_total"],
        "rss_growth": all(p["rss_growth_mb"] < t["rss_growth_mb"]
                          for p in result["processes"].values()),
        "bag_complete": (result["bag"]["joint_states_missing"] == 0
                         and result["bag"]["commands_without_state"] == 0
                         and result["bag"]["states_without_command"] == 0),
    }
    if "floor" in result:
        floor = result["floor"]["latency_us"]
        met["latency_p50_vs_floor"] = lat["p50"] <= t["floor_ratio"] * floor["p50"]
        met["latency_p99_vs_floor"] = lat["p99"] <= t["floor_ratio"] * floor["p99"]
    if "by_hand" in result:
        by_hand = result["by_hand"]
        met["by_hand_command_within_2s"] = (by_hand["command_after_start_s"] is not None and
                                            by_hand["command_after_start_s"]
                                            <= t["by_hand_command_after_start_s"])
        met["by_hand_held"] = by_hand["drops"] == t["by_hand_drops"]
    if "offline" in result:
        met["offline_real_time_factor"] = (result["offline"]["real_time_factor"]
                                           >= t["offline_real_time_factor"])
    return met


def side_by_side(results: dict[str, dict]) -> None:
    """The system runs' main figures in one table, a column per link."""
    rows = [("command mode fraction", lambda r: f"{r['command_mode_fraction']:.4f}"
             if r["reached_command_mode"] else "never entered"),
            ("state rate [Hz]", lambda r: f"{r['state_rate_hz']:.1f}"),
            ("late fraction", lambda r: f"{r['late_fraction']:.5f}"),
            ("latency p50 / p99 / max [µs]", lambda r: "{p50:.0f} / {p99:.0f} / {max:.0f}"
             .format(**r["latency_us"])),
            ("period p99 / max [µs]", lambda r: "{p99:.0f} / {max:.0f}".format(**r["period_us"])),
            ("compute p50 / p99 [µs]", lambda r: "{p50:.1f} / {p99:.1f}"
             .format(**r["compute_us"])),
            ("CPU total [% of one]", lambda r: f"{r['cpu_percent_total']:.0f}"),
            ("bag: states missing", lambda r: str(r["bag"]["joint_states_missing"]))]
    print(f"{'':30}" + "".join(f"{link:>24}" for link in results))
    for label, cell in rows:
        print(f"{label:30}" + "".join(f"{cell(r):>24}" for r in results.values()))


def main() -> None:
    """Run the three loops, write loop.json and loop.png, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="system run [s]")
    parser.add_argument("--baseline-duration", type=float, default=20.0)
    parser.add_argument("--inprocess-duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench")
    parser.add_argument("--no-rt", action="store_true", help="default scheduling")
    parser.add_argument("--loop-cpus", type=int, nargs=2, default=(SIM_CPU, CONTROLLER_CPU),
                        metavar=("SIM", "CONTROLLER"), help="CPU of each loop end (-1: any)")
    parser.add_argument("--remote-cpu", type=int, default=None,
                        help="lwr_fri's CPU (link fri_udp; default: the controller's)")
    parser.add_argument("--recorder-cpu", type=int, default=None,
                        help="-1: any (default: the simulator's, from --loop-cpus)")
    parser.add_argument("--floor-duration", type=float, default=20.0)
    parser.add_argument("--by-hand-duration", type=float, default=15.0,
                        help="the README's by-hand start [s]; 0: not run")
    parser.add_argument("--link", nargs="+", choices=LINKS, default=["dds"],
                        help="the loop's link; several: one system run each, side by side "
                        "(an FRI link always beside dds; the top level and loop.png are the "
                        "first link's)")
    parser.add_argument("--node-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a parameter for both loop nodes (repeatable)")
    parser.add_argument("--sim-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a parameter for lwr_sim alone, after --node-param (repeatable)")
    parser.add_argument("--controller-param", action="append", default=[],
                        metavar="NAME:=VALUE",
                        help="a parameter for saip_controller alone (repeatable)")
    parser.add_argument("--record-all", action="store_true", help="recorder -a (every topic)")
    parser.add_argument("--skip-references", action="store_true",
                        help="only the system run (no floor, inprocess, baseline)")
    args = parser.parse_args()
    out: Path = args.out
    (out / "logs").mkdir(parents=True, exist_ok=True)
    rt = not args.no_rt and rt_permitted()
    if not args.no_rt and not rt:
        print("bench: SCHED_FIFO not permitted here; default scheduling")
    clean_stale_shared_memory()
    recorder_cpu = args.loop_cpus[0] if args.recorder_cpu is None else args.recorder_cpu
    # an FRI loop's figures are read beside the DDS loop's: dds runs first unless named
    links = list(dict.fromkeys(args.link if "dds" in args.link else ["dds", *args.link]))
    runs = {link: run_system(out if i == 0 else out / link, args.duration, rt,
                             args.record_all, tuple(args.loop_cpus),
                             None if recorder_cpu < 0 else recorder_cpu,
                             args.node_param, args.sim_param, args.controller_param,
                             link, args.remote_cpu)
            for i, link in enumerate(links)}
    if not args.skip_references:  # each system run beside the floor of its own shape
        for link, run in runs.items():
            run["floor"] = run_floor(out, args.floor_duration, rt, tuple(args.loop_cpus), link,
                                     args.remote_cpu)
    result = runs.pop(links[0])
    for link, other in runs.items():
        other["met"] = verdict(other)
        result[link] = other
    if not args.skip_references:
        result["inprocess"] = run_inprocess(out, args.inprocess_duration, rt)
        result["baseline"] = run_baseline(out, args.baseline_duration)
        result["offline"] = run_offline_demo()
        if args.by_hand_duration > 0:
            result["by_hand"] = run_by_hand(out, args.by_hand_duration)
    result["targets"] = TARGETS
    result["met"] = verdict(result)
    result["load_average"] = os.getloadavg()
    (out / "loop.json").write_text(json.dumps(result, indent=2))
    plot(out)
    print(json.dumps({k: v for k, v in result.items() if k != "processes"}, indent=2))
    if runs:
        side_by_side({links[0]: result, **runs})
    print(f"bench: {out / 'loop.json'}, {out / 'loop.png'}")


if __name__ == "__main__":
    main()
