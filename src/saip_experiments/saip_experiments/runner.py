"""Run a scenario through the real nodes and record it to a bag.

Starts ``lwr_sim``, ``saip_controller`` and the recorder as separate processes, exactly as
``ros2 run`` would, and drives the scenario through topics and the standard parameter and
simulator services only. The loop's link (``link``): ``dds``, the simulator and the controller
talking over ROS topics; ``fri_udp``, the simulator playing the KRC of FRI 1.0 over UDP to
``lwr_fri``, which talks to the controller over the same topics (on free local ports); or
``fri_udp_direct``, the simulator's datagrams answered by the controller itself (its
``link:=fri_udp``), no DDS in the loop.
Events are applied when the simulated time reaches them:

* lockstep: at exactly their cycle. The runner pauses the simulator one cycle before the
  event, sends it, waits until the controller can have it, and steps on, so a lockstep run is
  reproducible whatever the machine's load. A periodic reference is one such event: one
  trajectory sent at its start, stamped with it, which the controller samples at every
  state's stamp (nothing is streamed in wall time);
* realtime: as soon as the simulated time has passed them (a user at a keyboard).

The run ends at ``duration``; every process is stopped (the recorder with SIGINT, so the bag
is finalized), and the bag path is returned with the cycle at which each event took effect.

One clock per run: the simulator's. lwr_sim stamps everything with the simulated time and
publishes it on ``/clock``; the controller, this runner's client node and the recorder run
with ``use_sim_time`` (the recorder's ``--use-sim-time``), so ``/diagnostics``, the setpoints
and the bag's record timestamps are on the arm's timeline too, in both clock modes (in real
time the simulated time follows the wall clock from 0). ``wall_time_bag`` keeps the bag's
record timestamps on the system clock instead. ``/clock`` goes out every 10th cycle in both
modes (lwr_sim's default ``clock_decimation``), so those timestamps resolve 10 ms: every cycle
cost a lockstep run a quarter of its speed (the controller's and this client's executors take
each ``/clock`` in Python; docs/performance.md). DDS discovery stays on this host unless the
caller set ``ROS_AUTOMATIC_DISCOVERY_RANGE``, and on config/fastdds.xml's transport unless the
caller named another profile (`apply_workspace_dds_defaults`).
"""

from __future__ import annotations

import shutil
import signal
import socket
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration as RclpyDuration
from rclpy.time import Time as RclpyTime
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from lwr_description import JOINT_NAMES
from saip_bringup.demo_set import CONTROLLER_CPU, LINKS, SIM_CPU
from saip_common.stamps import NS_PER_S, header_ns
from saip_experiments.bags import Bag
from saip_experiments.processes import (
    RECORDER_RT_PRIORITY,
    ProcessGroup,
    RosProcess,
    WaitTimeoutError,
    apply_workspace_dds_defaults,
    clean_stale_shared_memory,
    installed_executable,
    rt_permitted,
    rt_prefix,
    wait_until,
)
from saip_experiments.scenario import Event, Reference, Scenario
from saip_experiments.system import Collector, HarnessCallError, Newest, SystemClient
from saip_msgs.msg import LinkStatus, SaipState
from saip_tools.record import node_name as record_node_name

CONTROLLER = "/saip_controller"
PERIOD_S = 0.001
# Time for a message to reach a subscriber on this host while the simulator waits (for a
# setpoint: after its subscriber acknowledged it, time for the controller's callback to
# run); DDS on localhost delivers in well under a millisecond, this is the margin for a
# loaded machine.
DELIVERY_WAIT_S = 0.2
# Lockstep runs at several kHz: whenever the runner resumes the simulator it first sets
# lwr_sim's pause_at_cycle to the next event's cycle, then polls the simulated time every
# POLL_S until it stopped there.
POLL_S = 0.001
ANSWER_WAIT_S = 5.0
# Lockstep ends with the simulator paused and the last state's answer in (`_Driver._reach`);
# the recorder then takes what is still in flight, until nothing came for 0.3 s, and the bag
# must hold every cycle's message of each loop topic it records, else the run is run again
# (`_stop_recording`). A sample lost in transport would wait for the writer's next heartbeat
# (Fast DDS: every 3 s): the runner used to wait 3.5 s for that at the end of every run, from
# when the shared-memory ports held 512 messages; with 8192 (config/fastdds.xml) none of the
# lockstep runs of `make experiments` was disturbed without it (docs/performance.md).
LOOP_TOPICS = ("/joint_states", "/torque_command", f"{CONTROLLER}/state")
# A service response sent before the client's response reader is matched is lost (the
# request was served): the first call to the simulator is repeated until answered.
CONNECT_ATTEMPTS, CONNECT_TIMEOUT_S = 6, 5.0
RUN_ATTEMPTS = 3  # a lockstep run disturbed at its start or in its record is run again


class LinkNotReadyError(RuntimeError):
    """The FRI link never entered command mode: says what its quality figures were."""

    def __init__(self, last: list[LinkStatus]) -> None:
        if not last:
            super().__init__("no link status from lwr_sim: is it running?")
            return
        s = last[0]
        super().__init__(
            f"the FRI link stayed in MONITOR mode for {COMMAND_MODE_WAIT_S:g} s: quality "
            f"{QUALITY_NAMES.get(s.quality, s.quality)}, answer rate {s.answer_rate:.2f}, "
            f"latency mean {s.latency_mean * 1e6:.0f} µs (p99 {s.latency_p99 * 1e6:.0f} µs), "
            f"jitter {s.jitter * 1e6:.0f} µs, {s.total_misses} cycles missed. Command mode "
            "needs quality OK (lwr_sim's answer_rate_ok, latency_ok, jitter_ok) for "
            "command_mode_entry_cycles in a row: this machine answers too slowly in real "
            "time (docs/performance.md). Use --clock lockstep, free the cores, or run where "
            "SCHED_FIFO is permitted."
        )


QUALITY_NAMES = {LinkStatus.QUALITY_UNACCEPTABLE: "UNACCEPTABLE", LinkStatus.QUALITY_BAD: "BAD",
                 LinkStatus.QUALITY_OK: "OK", LinkStatus.QUALITY_PERFECT: "PERFECT"}
COMMAND_MODE_WAIT_S = 60.0
TOOL_POSE_WAIT_S = 30.0


@dataclass
class RunResult:
    """Where a run's data is and when each event took effect (cycle index = stamp / 1 ms)."""

    scenario: Scenario
    out_dir: Path
    bag: Path
    clock_mode: str
    wall_time_s: float
    event_cycles: list[tuple[str, int]] = field(default_factory=list)
    logs: dict[str, Path] = field(default_factory=dict)
    loop_record: Path | None = None  # realtime: lwr_sim's record of every cycle
    link: str = "dds"


# The simulator's decimated topics that lockstep runs publish every cycle: the offline runner
# records them (`saip_experiments.offline`). Not /clock: no result reads it (module docstring).
EVERY_CYCLE_TOPICS = ("tool_pose_decimation", "contacts_decimation")


def node_args(scenario: Scenario, clock_mode: str, loop_record: Path | None = None
              ) -> tuple[list[str], list[str]]:
    """``--ros-args ...`` of the simulator and the controller for a run in ``clock_mode``;
    lwr_sim records every real-time cycle to ``loop_record`` (latency, command mode, misses)."""
    sim_args = [*scenario.ros_args("lwr_sim"), "-p", f"clock_mode:={clock_mode}"]
    if loop_record is not None:
        sim_args += ["-p", f"loop_record_file:={loop_record}"]
    # lwr_sim is the clock's source; the controller stamps /diagnostics on it
    controller_args = [*scenario.ros_args("saip_controller"), "-p", "use_sim_time:=true"]
    if clock_mode == "lockstep":  # every cycle of what the offline runner records
        sim_args += [arg for name in EVERY_CYCLE_TOPICS if name not in scenario.sim
                     for arg in ("-p", f"{name}:=1")]
        # Paused by itself once state 0 is out, before anyone listens: no cycle runs before
        # the runner steps it, so every run starts alike (state 0 unanswered, controller and
        # recorder from state 1 on), however long the processes take to start.
        if "pause_at_cycle" not in scenario.sim:
            sim_args += ["-p", "pause_at_cycle:=0"]
        # a lockstep loop runs flat out: under SCHED_FIFO it would crowd out the recorder
        controller_args += ["-p", "thread_priority:=0"]
    else:  # the placement `make bench` measured best (saip_experiments.processes)
        for args, params, cpu in ((sim_args, scenario.sim, SIM_CPU),
                                  (controller_args, scenario.controller, CONTROLLER_CPU)):
            if "cpu_affinity" not in params:
                args += ["-p", f"cpu_affinity:={cpu}"]
    return sim_args, controller_args


def free_udp_ports(count: int) -> list[int]:
    """Ports no UDP socket on this host uses now (the kernel's choice), for one run."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(count)]
    try:
        for sock in socks:
            sock.bind(("127.0.0.1", 0))
        return [sock.getsockname()[1] for sock in socks]
    finally:
        for sock in socks:
            sock.close()


def fri_udp_args(scenario: Scenario, clock_mode: str, remote_port: int, krc_port: int
                 ) -> tuple[list[str], list[str]]:
    """The simulator's extra parameters to play the KRC to ``lwr_fri`` on this host, and
    ``lwr_fri``'s ``--ros-args``: in lockstep it waits for each answer as long as the simulator
    does, and keeps the normal scheduler; in real time it shares the controller's CPU."""
    sim = krc_args(remote_port, krc_port)
    remote = ["--ros-args", "-p", f"listen_port:={remote_port}", "-p", f"krc_port:={krc_port}"]
    if clock_mode == "lockstep":
        timeout = scenario.sim.get("lockstep_timeout", 1.0)
        remote += ["-p", f"answer_timeout:={timeout}", "-p", "thread_priority:=0"]
    else:
        remote += ["-p", f"cpu_affinity:={CONTROLLER_CPU}"]
    return sim, remote


def krc_args(remote_port: int, krc_port: int) -> list[str]:
    """The simulator's parameters to play the KRC to a remote side on this host."""
    return ["-p", "link:=fri_udp", "-p", f"fri_remote_port:={remote_port}",
            "-p", f"fri_krc_port:={krc_port}"]


def direct_args(remote_port: int, krc_port: int) -> list[str]:
    """The controller's parameters to be the remote side itself (``link:=fri_udp``)."""
    return ["-p", "link:=fri_udp", "-p", f"listen_port:={remote_port}",
            "-p", f"krc_port:={krc_port}"]


def run_scenario(
    scenario: Scenario, out_dir: Path, clock_mode: str = "lockstep",
    on_progress: Callable[[str], None] = print,
    wall_time_bag: bool = False,
    link: str = "dds",
) -> RunResult:
    """Run one scenario over ``link`` (`LINKS`); the bag goes to ``out_dir/bag``, its record
    timestamps on the simulated clock (the system clock with ``wall_time_bag``). A lockstep
    run whose start or record was disturbed (`RunDisturbedError`) is run again, from fresh
    processes."""
    apply_workspace_dds_defaults()
    clean_stale_shared_memory()
    for attempt in range(1, RUN_ATTEMPTS + 1):
        try:
            return _run_once(scenario, out_dir, clock_mode, on_progress,
                             wall_time_bag, link)
        except RunDisturbedError as exc:
            if attempt == RUN_ATTEMPTS:
                raise
            on_progress(f"[{scenario.name}] run {attempt} disturbed ({exc}): again")
            shutil.rmtree(out_dir / "bag", ignore_errors=True)
    raise AssertionError("unreachable")


def _run_once(scenario: Scenario, out_dir: Path, clock_mode: str,
              on_progress: Callable[[str], None], wall_time_bag: bool, link: str
              ) -> RunResult:
    out_dir.mkdir(parents=True, exist_ok=True)
    logs = out_dir / "logs"
    logs.mkdir(exist_ok=True)
    bag = out_dir / "bag"
    if bag.exists():
        raise FileExistsError(f"{bag} exists: remove it or choose another output")
    loop_record = out_dir / "loop_record.json" if clock_mode == "realtime" else None
    args = loop_args(scenario, clock_mode, loop_record, link)
    # Real time: the recorder under SCHED_FIFO just below the loop ends, on the simulator's CPU,
    # where permitted (as `make bench`); the loop ends place themselves (node parameters).
    rt = clock_mode == "realtime" and rt_permitted()
    started = time.monotonic()
    with ProcessGroup(logs) as procs, SystemClient(use_sim_time=True) as client:
        direct = link == "fri_udp_direct"
        bag_clock = [] if wall_time_bag else ["--use-sim-time"]
        record = [*rt_prefix(scenario.sim.get("cpu_affinity", SIM_CPU), rt,
                             RECORDER_RT_PRIORITY),
                  installed_executable("saip_tools", "record"), "-o", str(bag), *bag_clock,
                  *scenario.record]
        # Real time: the recorder and this client's readers exist before the loop does, as in
        # `make bench`. A process's first send to a reader that waited idle may sleep 333 ms
        # in Fast DDS' shared-memory health check (docs/performance.md, "A third of a
        # second"); so it happens as the loop's processes start, not in the running loop.
        # (Lockstep: after, so that every run's bag starts alike, from state 1.)
        recorder = procs.start("recorder", record) if clock_mode == "realtime" else None
        status = client.collect(LinkStatus, "/lwr_sim/link_status")
        # Real time: a pose event keeps the tool's orientation from this topic. (Lockstep:
        # from the controller's ~/state of the cycle, which the runner reads anyway; a reader
        # more of a topic the simulator publishes every cycle would cost each cycle.)
        tool = (client.newest(PoseStamped, "/lwr_sim/tool_pose") if clock_mode == "realtime"
                else None)
        loop, control = _start_loop(procs, client, clock_mode, args, direct)
        recorder = recorder or procs.start("recorder", record)
        for topic in scenario.record:
            if topic != "/diagnostics":
                client.wait_for_subscription(topic, recorder_node(recorder), 60.0, recorder)
        # The controller must be listening before the first cycle is stepped: a state it
        # misses, or answers after lockstep_timeout, would make the run depend on start-up.
        # This graph shows its subscription; that the state's publisher has matched it is
        # lockstep_readers' part (DDS link; through lwr_fri the race is still open).
        if not direct:  # (a direct controller listened before the simulator started)
            client.wait_for_subscription("/joint_states", "saip_controller", 60.0,
                                         _named(loop, "saip_controller"))
        if clock_mode == "lockstep":  # every cycle, to stop at exact ones: the newest only
            clock: Collector | Newest = client.newest(JointState, "/joint_states")
            states: Newest | None = client.newest(SaipState, f"{CONTROLLER}/state")
        else:  # no reader of the 1 kHz topics beside the recorder: each one costs the loop
            clock, states = status, None
        driver = _Driver(client, control, clock, states, tool, clock_mode == "lockstep")

        def in_command() -> bool:
            _check_alive(loop)
            return any(s.mode == LinkStatus.MODE_COMMAND for s in status.snapshot())

        if driver.lockstep:  # step into command mode, from an answered state 1
            driver.step_one()
            _check_first_answer(states)
            while not in_command():
                driver.step_one()
        try:
            wait_until(in_command, "the FRI link in command mode", COMMAND_MODE_WAIT_S)
        except WaitTimeoutError:
            raise LinkNotReadyError(status.snapshot()[-1:]) from None
        if tool is not None and any(e.kind == "pose" and "quat_xyzw" not in e.data
                                    for e in scenario.events):
            # a pose event keeps the tool's orientation, read from this topic: its reader
            # can match after the link is in command mode (CI: none 0.5 s after it)
            wait_until(lambda: len(tool) > 0, "the simulator's tool pose", TOOL_POSE_WAIT_S)
        on_progress(f"[{scenario.name}] {clock_mode}: link in command mode, running "
                    f"{scenario.duration:g} s")
        event_cycles = driver.run(scenario, on_progress)
        _stop_recording(recorder, control if driver.lockstep else None, bag,
                        round(scenario.duration / PERIOD_S), scenario.record)
        _end_loop(loop, driver.lockstep)
    return RunResult(scenario=scenario, out_dir=out_dir, bag=bag, clock_mode=clock_mode,
                     wall_time_s=time.monotonic() - started, event_cycles=event_cycles,
                     logs={p.name: p.log_path for p in procs.processes},
                     loop_record=loop_record, link=link)


def _named(loop: list[RosProcess], name: str) -> RosProcess:
    return next(proc for proc in loop if proc.name == name)


def _check_alive(loop: list[RosProcess]) -> None:
    """RuntimeError with its output if a loop process has exited."""
    for proc in loop:
        if not proc.running():
            raise RuntimeError(f"{proc.name} died during the run:\n{proc.output()}")


def _end_loop(loop: list[RosProcess], lockstep: bool) -> None:
    """Check that every loop process lived through the run; in real time, stop the simulator
    first: its loop record (the run's loop figures) then ends with the run, not with the
    cycles it would count as missed while the controller, stopped before it, shuts down."""
    _check_alive(loop)
    if not lockstep:
        sim = _named(loop, "lwr_sim")
        if sim.stop() != 0:  # then its loop record may be missing or cut short
            raise RuntimeError(f"lwr_sim did not stop cleanly:\n{sim.output()}")


def loop_args(scenario: Scenario, clock_mode: str, loop_record: Path | None, link: str
               ) -> tuple[list[str], list[str], list[str] | None]:
    """``--ros-args`` of the simulator, the controller and (fri_udp) lwr_fri."""
    if link not in LINKS:
        raise ValueError(f"link {link!r}: one of {LINKS}")
    sim_args, controller_args = node_args(scenario, clock_mode, loop_record)
    if link == "dds":
        if clock_mode == "lockstep" and "lockstep_readers" not in scenario.sim:
            # State 1 reaches each of its readers (`_run_once`): the controller, this runner's
            # clock and the recorder if it records the topic. A run whose controller missed it
            # was run again (5 of 22 in `make experiments`).
            readers = 2 + ("/joint_states" in scenario.record)
            sim_args += ["-p", f"lockstep_readers:={readers}"]
        return sim_args, controller_args, None
    if link == "fri_udp_direct":
        ports = free_udp_ports(2)
        return [*sim_args, *krc_args(*ports)], [*controller_args, *direct_args(*ports)], None
    extra, remote_args = fri_udp_args(scenario, clock_mode, *free_udp_ports(2))
    return [*sim_args, *extra], controller_args, remote_args


def _start_loop(procs: ProcessGroup, client: SystemClient, clock_mode: str,
                args: tuple[list[str], list[str], list[str] | None], direct: bool,
                ) -> tuple[list[RosProcess], _SimControl]:
    """Start the loop's processes: the remote side first, listening before the simulator's
    first state (lwr_fri, or with ``direct`` the controller itself); the simulator, paused at
    once in lockstep; then the controller, unless it is the remote side."""
    sim_args, controller_args, remote_args = args
    loop = []

    def start_listening(name: str, ros_args: list[str]) -> None:
        remote = procs.start(name, [installed_executable(name), *ros_args])
        # its socket is bound before it creates the joint_states publisher (lwr_fri.endpoint)
        client.wait_for_publisher("/joint_states", name, 60.0, remote)
        loop.append(remote)

    if direct:
        start_listening("saip_controller", controller_args)
    elif remote_args is not None:
        start_listening("lwr_fri", remote_args)
    sim = procs.start("lwr_sim", [installed_executable("lwr_sim"), *sim_args])
    loop.append(sim)
    control = _SimControl(client)
    if clock_mode == "lockstep":  # paused by itself at state 0 (node_args)
        control.connect(sim)
    if not direct:
        loop.append(procs.start("saip_controller", [installed_executable("saip_controller"),
                                                    *controller_args]))
    return loop, control


class RunDisturbedError(RuntimeError):
    """A lockstep run that did not start or record as every run must: the controller did not
    answer state 1 (its subscription was not matched yet: the graph showed it before DDS
    did, under load), or the bag misses a state."""


def _check_first_answer(states: Newest | None) -> None:
    """After the first step: the controller answered state 1, as in every other run. Its
    ~/state may also be late for this collector; then the run counts as disturbed too."""
    assert states is not None
    first_ns = round(PERIOD_S * NS_PER_S)
    try:
        wait_until(lambda: states.newest_stamp_ns() == first_ns,
                   "the controller's answer to state 1", ANSWER_WAIT_S, POLL_S)
    except WaitTimeoutError:
        raise RunDisturbedError("no answer to state 1 seen") from None


def recorder_node(recorder: RosProcess) -> str:
    """The node name of a started ``saip_tools record``."""
    return record_node_name(recorder.pid)


def _stop_recording(recorder: RosProcess, control: _SimControl | None, bag: Path,
                    last_cycle: int, recorded: tuple[str, ...]) -> None:
    """Stop the recorder (SIGINT: it writes what is in flight, then finalizes the bag).
    Lockstep (``control``): first make sure the simulator is paused (it paused itself at the
    end), and afterwards check that the bag holds each cycle's message of every loop topic
    recorded (`LOOP_TOPICS`), else the run is refused as disturbed (a later reader would
    silently see a shorter run)."""
    if control is not None:  # nothing new while the recorder writes what is in flight
        control.pause(True)
    recorder.send(signal.SIGINT)
    recorder.wait(timeout_s=60.0)
    if control is None:
        return
    expected = [topic for topic in LOOP_TOPICS if topic in recorded]
    counts = Counter(message.topic for message in Bag(bag).messages(expected))
    # states 1..last_cycle, each answered: state 0 goes out before anyone listens
    short = {topic: counts[topic] for topic in expected if counts[topic] != last_cycle}
    if short:
        raise RunDisturbedError(f"{bag}: of {last_cycle} cycles, {short} recorded: the "
                                "recorder missed some")


class _SimControl:
    """lwr_sim's pause and step services and its pause_at_cycle parameter, remembering
    whether the simulation is paused."""

    def __init__(self, client: SystemClient) -> None:
        self._client = client
        self.paused = False

    def pause(self, paused: bool) -> None:
        self._client.sim("pause", paused)
        self.paused = paused

    def connect(self, sim: RosProcess) -> None:
        """Make sure the services answer before the run depends on them: the step client
        created now (long before the first step), and ~/pause called until its response
        arrives (idempotent: the simulator already paused itself at state 0). If the
        simulator exits first (a scene it cannot build), its output says why."""
        self._client.prepare(Trigger, "/lwr_sim/step", process=sim)
        for attempt in range(CONNECT_ATTEMPTS):
            try:
                self._client.call(SetBool, "/lwr_sim/pause", SetBool.Request(data=True),
                                  timeout_s=CONNECT_TIMEOUT_S)
                break
            except WaitTimeoutError:
                if attempt == CONNECT_ATTEMPTS - 1:
                    raise
        self.paused = True

    def step(self) -> None:
        self._client.sim("step")

    def pause_at(self, cycle: int) -> None:
        """Have the simulator pause itself once it has published the state of ``cycle``."""
        (result,) = self._client.set_parameters("/lwr_sim", pause_at_cycle=cycle)
        if not result.successful:
            raise RuntimeError(f"lwr_sim refused pause_at_cycle {cycle}: {result.reason}")


class _Driver:
    """Applies a scenario's events and references as simulated time passes."""

    def __init__(self, client: SystemClient, control: _SimControl, clock: Collector | Newest,
                 states: Newest | None, tool: Newest | None, lockstep: bool) -> None:
        self.client = client
        self.clock = clock  # stamped messages of the simulator: simulated time
        self.states = states
        self.tool = tool
        self.lockstep = lockstep
        self.control = control
        self.event_cycles: list[int] = []  # cycles (one before each event) to stop at

    def step_one(self) -> None:
        """One cycle of the paused simulator; returns once its state is in."""
        count = len(self.clock)
        self.control.step()
        wait_until(lambda: len(self.clock) > count, "one stepped cycle", 60.0, POLL_S)

    def now_ns(self) -> int:
        return self.clock.newest_stamp_ns()

    def run(self, scenario: Scenario, on_progress: Callable[[str], None]) -> list[tuple[str, int]]:
        """Apply every event, and every reference as one trajectory at its start, at exactly
        its cycle; then run to the end."""
        applied: list[tuple[str, int]] = []
        timeline: list[tuple[float, Event | Reference]] = [(e.t, e) for e in scenario.events]
        timeline += [(ref.start, ref) for ref in scenario.references]
        timeline.sort(key=lambda item: item[0])
        period_ns = round(PERIOD_S * NS_PER_S)
        end_ns = round(scenario.duration * NS_PER_S)
        # the simulator stops by itself one cycle before each event and at the end: in
        # lockstep no cycle runs beyond the duration, however late the runner's calls come
        self.event_cycles = sorted([(round(t * NS_PER_S) - period_ns) // period_ns
                                    for t, _ in timeline] + [end_ns // period_ns])
        for t, item in timeline:
            cycle = self._reach(round(t * NS_PER_S) - period_ns, scenario, exact=True)
            label = item.label or item.kind if isinstance(item, Event) else f"{item.kind} start"
            if isinstance(item, Event):
                self._apply(item)
            else:
                self.client.publish(JointTrajectory, f"{CONTROLLER}/target_joints",
                                    reference_trajectory(item), delivered=self.lockstep)
            self._resume()
            applied.append((label, cycle + 1))
            on_progress(f"[{scenario.name}] t={t:g} s: {label}")
        self._reach(end_ns, scenario, exact=True)
        return applied

    def _reach(self, target_ns: int, scenario: Scenario, exact: bool) -> int:
        """Wait until the simulation has published the state at target_ns; with ``exact`` in
        lockstep, stop right there (paused). Returns the cycle reached."""
        timeout = max(60.0, 30.0 * scenario.duration)
        period_ns = round(PERIOD_S * NS_PER_S)
        if self.now_ns() < target_ns:
            if self.control.paused:
                self._unpause()
            wait_until(lambda: self.now_ns() >= target_ns,
                       f"simulated time {target_ns / NS_PER_S:g} s", timeout, POLL_S)
        states = self.states  # collected in lockstep only
        if not (exact and self.lockstep) or states is None:
            return self.now_ns() // period_ns
        self.control.paused = True  # armed by _unpause, the simulator stopped at this cycle
        # Wait for the controller's ~/state of this cycle: then the event cannot reach it a
        # cycle early, and a pose event keeps this cycle's orientation. If it does not come
        # (under load), the newest state received stands in.
        try:
            wait_until(lambda: states.newest_stamp_ns() >= target_ns,
                       "the controller's state", ANSWER_WAIT_S, POLL_S)
        except WaitTimeoutError:
            print(f"runner: no ~/state of the cycle before the event at {target_ns / NS_PER_S:g} s "
                  "received; using the newest", file=sys.stderr)
        # A simulator that ran past this cycle shows it here most of the time: its next state
        # follows the answer at once (test_scenario_runner holds the exact stop).
        if self.now_ns() != target_ns:
            raise RuntimeError(f"missed the event at {target_ns / NS_PER_S:g} s (now "
                               f"{self.now_ns() / NS_PER_S:g} s)")
        return self.now_ns() // period_ns

    def _resume(self) -> None:
        if self.lockstep:
            time.sleep(DELIVERY_WAIT_S)  # the setpoint reaches the controller while paused
            self._unpause()

    def _unpause(self) -> None:
        """Resume the paused (lockstep) simulator, armed first to stop by itself at the next
        event's cycle: a late call can then never let it run past an event."""
        now = self.now_ns() // round(PERIOD_S * NS_PER_S)
        self.control.pause_at(next((c for c in self.event_cycles if c > now), -1))
        self.control.pause(False)

    def _apply(self, event: Event) -> None:
        d = event.data
        if event.kind == "pose":
            quat = d.get("quat_xyzw") or _current_quat(self.states, self.tool)
            self.client.send_pose(d["xyz"], quat, delivered=self.lockstep)
        elif event.kind == "joints":
            self._send_joints(event)
        elif event.kind == "set":
            for result in self.client.set_parameters(CONTROLLER, **d):
                if not result.successful:
                    raise HarnessCallError(f"setting {dict(d)} refused: {result.reason}")
        elif event.kind == "push":
            self.client.push(d["link"], d["force"], d["duration"])
        elif event.kind == "phantom":
            self.client.move_phantom(d["xyz"])

    def _send_joints(self, event: Event) -> None:
        self.client.publish(JointTrajectory, f"{CONTROLLER}/target_joints",
                            joints_trajectory(event), delivered=self.lockstep)


def _stamp(t: float) -> Time:
    return RclpyTime(nanoseconds=round(t * NS_PER_S)).to_msg()


def joints_trajectory(event: Event) -> JointTrajectory:
    """A ``joints`` event as a one-point trajectory stamped with the event's time."""
    d = event.data
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.header.stamp = _stamp(event.t)
    msg.points = [JointTrajectoryPoint(
        positions=[float(v) for v in d["positions"]],
        velocities=[float(v) for v in d.get("velocities", [])],
        accelerations=[float(v) for v in d.get("accelerations", [])])]
    return msg


def reference_trajectory(ref: Reference) -> JointTrajectory:
    """A periodic reference as one trajectory from its start to its stop: a point every
    ``ref.period`` with r, ṙ, r̈ (the controller interpolates quintically between them),
    stamped with its start time."""
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.header.stamp = _stamp(ref.start)
    n = int(round((ref.stop - ref.start) / ref.period, 9))
    points = []
    for k in range(n + 1):
        r, rd, rdd = ref.at(ref.start + k * ref.period)
        since_start = RclpyDuration(nanoseconds=round(k * ref.period * NS_PER_S)).to_msg()
        points.append(JointTrajectoryPoint(positions=r, velocities=rd, accelerations=rdd,
                                           time_from_start=since_start))
    msg.points = points
    return msg


def _current_quat(states: Newest | None,
                  tool: Newest | None) -> tuple[float, float, float, float]:
    """The tool's orientation now: a pose event without one keeps it. From the controller's
    ~/state (lockstep), or from the simulator's tool pose (real time)."""
    recent = states.snapshot() if states is not None else []
    if recent:
        o = max(recent, key=header_ns).tool_pose.orientation
    else:
        poses = tool.snapshot() if tool is not None else []
        if not poses:
            raise HarnessCallError("no tool pose received: cannot keep the tool's orientation")
        o = max(poses, key=header_ns).pose.orientation
    return (o.x, o.y, o.z, o.w)
