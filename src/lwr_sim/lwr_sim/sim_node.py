"""The ``lwr_sim`` node: the MuJoCo LWR 4+ behind an FRI-like link, over DDS or FRI 1.0 UDP.

A thin shell: `World` (MuJoCo) and `FriLink` (FRI semantics) do the work, in the per-cycle
order of `lwr_sim.sim_cycle.SimCycle`, which the offline runner shares; this node moves their
data to and from messages. One cycle, in the main thread (never an rclpy timer, whose period
drifts):

1. the state goes out on ``joint_states`` at the cycle's slot, stamped with the simulation
   time, which the controller echoes in its ``torque_command``; the observers' topics follow
   at once (link status, tool pose, contacts, each every ``*_decimation`` cycles), while the
   controller computes, off the loop's critical chain (in lockstep, which publishes every
   topic every cycle, they were a large part of it: docs/performance.md);
2. the cycle thread takes commands itself (`HotSubscription`) until the answer is in, or
   until the cycle's deadline at the latest, polling for the first ``answer_poll`` seconds
   (`lwr_sim.answer_wait`); then ``/clock`` goes out (every
   ``clock_decimation`` cycles), where it always went: a controller with ``use_sim_time``
   reads it, and its executor's callback then runs after the controller has answered, not
   as the state arrives (the reason; this placement was not measured apart);
3. ``FriLink.tick`` closes the cycle: the answer counts if it came in time, otherwise the
   previous command is held (or the arm brakes);
4. ``World.advance`` steps the physics one cycle with that torque, so the next state is
   ready before its slot: an answer closes its cycle at once (realtime), and the time left
   to the deadline is spent taking any repeated or late answers, which are counted. The full
   observation the next state's observers' topics need (`World.observe`, when one is due or
   something touches) is taken right after the advance, in that idle time, not while the
   answer is awaited.

Closing early changes when the physics is computed, not what: the torque over a simulated
cycle is the same (the answer, or the held one at the deadline), and the state goes out at
its slot instead of a tick and a physics step after it, which leaves the controller that
much more of the cycle (docs/performance.md).

Services and parameters run on an executor in a background thread (docs/performance.md).

The link (``link``): *dds* publishes the state on ``joint_states`` and takes commands from
``torque_command``; *fri_udp* plays the KRC of FRI 1.0 (`lwr_sim.krc_udp`): the state goes out
as a measurement datagram and commands come back as datagrams, while the same state and link
status still go to DDS observers, as ``~/krc/joint_states`` and ``~/krc/link_status`` (the
remote side, e.g. lwr_fri, publishes ``joint_states`` and ``/lwr_sim/link_status`` itself).

Clocking (``clock_mode``): *realtime* paces cycles against absolute wall-clock deadlines;
*lockstep* waits after each state for the command answering it (up to ``lockstep_timeout``),
so a run is identical whatever the machine's load. In lockstep the link sees simulated time,
so an answer that comes before the timeout has zero latency for the quality figures.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from lwr_description import BASE_FRAME
from lwr_sim.answer_wait import wait_for_answer
from lwr_sim.fri import CommandVerdict, CycleDecision, Mode, reported
from lwr_sim.krc_udp import Command, KrcUdpLink
from lwr_sim.loop_record import LoopRecord
from lwr_sim.peak_window import PeakWindow
from lwr_sim.scene import Pose, Scene, SceneError, load_scene
from lwr_sim.sim_cycle import SimCycle, stamp_of
from lwr_sim.sim_parameters import SCHEMA, SimParameters
from lwr_sim.world import StepResult, World, WorldError
from saip_common.cdr import (
    CdrError,
    JointStateEncoder,
    StampedEncoder,
    TorqueCommandDecoder,
)
from saip_common.hot_loop import CYCLE_QOS, PUBLISH_QOS, GcPacer, HotSubscription, run_cycle_node
from saip_common.joint_order import JointNamesError, JointOrder
from saip_common.ros import ParameterBinding
from saip_msgs.msg import ContactStatus, LinkStatus, TorqueCommand
from saip_msgs.srv import ApplyPush, SetPhantomPose

NODE_NAME = "lwr_sim"
REPEATS_MAX = 64  # answers taken at a slot at most (the rest wait for the next one)
READERS_POLL_S = 0.001  # `lockstep_readers`: how often the matched readers are counted
READERS_WARN_S = 5.0  # and after how long a wait for them is logged


class LwrSimNode(Node):
    """Publishes the simulated arm's state every cycle and applies the torque commands."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self._params = ParameterBinding(self, SCHEMA)
        p: SimParameters = self._params.current
        scene = load_scene(p.scene_file) if p.scene_file else Scene()
        self._world = World(p, scene)
        self._names = tuple(self._world.joint_names)
        self._order = JointOrder(self._names)
        self._nan_command = np.full(len(self._names), np.nan)
        self.lockstep = p.clock_mode == "lockstep"
        self._lock = threading.Lock()  # FriLink and World: cycle thread vs service callbacks
        self._running = threading.Event()
        self._running.set()
        self._paused = False
        self._answered = False  # the last closed cycle's state was answered: poll for the next
        self._unheard = False  # lockstep: state 0 went out with no reader matched
        self._steps_requested = 0
        self._stop = threading.Event()
        self._krc = (KrcUdpLink(p, self._world, warn=self._warn_throttled)
                     if p.link == "fri_udp" else None)
        self._reset_link(self._world.reset())

        observed = "~/krc/" if self._krc is not None else ""  # the remote side has the names
        self._pub_state = self.create_publisher(JointState, f"{observed}joint_states",
                                                PUBLISH_QOS)
        self._pub_clock = self.create_publisher(Clock, "/clock", PUBLISH_QOS)
        self._pub_status = self.create_publisher(LinkStatus, f"{observed or '~/'}link_status",
                                                 PUBLISH_QOS)
        self._pub_pose = self.create_publisher(PoseStamped, "~/tool_pose", PUBLISH_QOS)
        self._pub_robot_wrench = self.create_publisher(
            WrenchStamped, "~/contact_wrench", PUBLISH_QOS
        )
        self._pub_phantom_wrench = self.create_publisher(
            WrenchStamped, "~/phantom_wrench", PUBLISH_QOS
        )
        self._pub_contact = self.create_publisher(ContactStatus, "~/contact_status", PUBLISH_QOS)
        self._commands: HotSubscription | None = None
        if self._krc is None:
            self._commands = HotSubscription(self, TorqueCommand, "torque_command", CYCLE_QOS,
                                             raw=True)
        self._take = self._commands.take if self._krc is None else self._krc.take
        self._decode = self._decode_dds if self._krc is None else self._krc.decode
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(SetBool, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/step", self._srv_step)
        self.create_service(SetPhantomPose, "~/set_phantom_pose", self._srv_phantom)
        self.create_service(ApplyPush, "~/apply_push", self._srv_push)

        # The per-cycle messages go raw: the state's constant part is serialized once, and
        # commands are decoded from their bytes (`saip_common.cdr`, docs/performance.md).
        self._state_encoder = JointStateEncoder(self._names, BASE_FRAME)
        self._command_decoder = TorqueCommandDecoder(self._names)
        # So do the observers' topics (a message object filled and published: 21 µs here, the
        # bytes 2.5 and their encoding 0.8-1.3); a lockstep run publishes them every cycle.
        self._pose_encoder = StampedEncoder(PoseStamped, frame_id=BASE_FRAME)
        self._wrench_encoder = StampedEncoder(WrenchStamped, frame_id=BASE_FRAME)
        self._contact_encoder = StampedEncoder(ContactStatus, frame_id=BASE_FRAME)
        self.get_logger().info(
            f"{len(self._names)} joints, {p.clock_mode} clock, cycle {p.cycle_time * 1e3:g} ms, "
            f"gravity {'by the robot' if p.gravity_by_robot else 'not compensated'}, "
            f"scene: {p.scene_file or 'arm alone'}"
        )
        if self._krc is not None:
            self.get_logger().info(
                f"link fri_udp: KRC at {self._krc.local_address[0]}:{self._krc.local_address[1]}"
                f", remote side at {p.fri_remote_host}:{p.fri_remote_port}")

    def stop(self) -> None:
        """Make the cycle loop return (from another thread); idempotent."""
        self._stop.set()
        self._running.set()

    def _counters(self) -> dict[str, int]:
        with self._lock:
            s = self._sim.link.status()
        return {"cycles": s.cycles, "answered": s.answered, "total_misses": s.total_misses,
                "late": s.late, "duplicates": s.duplicates, "rejected": s.rejected,
                "unknown_stamps": s.unknown_stamps, "faults": s.faults}

    def write_record(self) -> None:
        """Write the run's record (from the first answered cycle on) if ``loop_record_file``."""
        path = self._params.current.loop_record_file
        if path and self._record_base is not None:
            base = self._record_base
            counters = {k: v - base[k] for k, v in self._counters().items()}
            self.record.write(Path(path), {**counters, "mode": self._sim.link.mode.name})

    def destroy_node(self) -> None:
        """Release the hot subscription's wait set (or the KRC's socket), then the node."""
        if self._commands is not None:
            self._commands.destroy()
        if self._krc is not None:
            self._krc.close()
        super().destroy_node()

    def _warn_throttled(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=1.0)

    # --- the cycle -------------------------------------------------------------------------

    def _reset_link(self, result: StepResult) -> None:
        self._sim = SimCycle(self._world, self._params.current, result)
        self._contacts = PeakWindow()
        self._observation = self._observe_if_needed()
        if self._krc is not None:  # the datagram of the new session's first state
            self._prepare_datagram()
        self.record = LoopRecord(self._params.current.cycle_time)
        self._record_base: dict[str, int] | None = None  # link counters when recording began

    def run(self) -> None:
        """The cycle loop, until `stop` or shutdown; call from the main thread."""
        period = self._params.current.cycle_time
        gc_pacer = GcPacer()
        try:
            self._publish_state()
            self._pause_if_due()
            deadline = time.monotonic() + period
            while not self._stop.is_set() and self.context.ok():
                if not self._wait_turn():
                    deadline = time.monotonic() + period  # no catch-up burst after a pause
                    continue
                if self.lockstep:
                    wait_s = 0.0 if self._unheard else self._params.current.lockstep_timeout
                    self._take_answer(time.monotonic() + wait_s)
                    decision = self._close_cycle()
                    self._await_readers()
                else:
                    self._take_answer(deadline)
                    decision = self._close_cycle()
                    self._take_repeats(deadline)
                    deadline += period
                    if time.monotonic() > deadline:  # overran a whole cycle: re-anchor
                        deadline = time.monotonic() + period
                self._publish_state()
                self._pause_if_due()
                if decision.mode_changed:
                    self._log_mode(decision.mode, decision.reason.value)
                gc_pacer.cycle_done()
        finally:
            gc_pacer.stop()

    def _await_readers(self) -> None:
        """``lockstep_readers``: hold the first state after state 0 until that many readers of
        joint_states are matched; say once, after READERS_WARN_S, whom it waits for."""
        wanted = self._params.current.lockstep_readers
        if not wanted or self._sim.cycle != 1 or self._krc is not None:
            return
        warn_at = time.monotonic() + READERS_WARN_S
        while (matched := self._pub_state.get_subscription_count()) < wanted:
            if self._stop.is_set() or not self.context.ok():
                return
            if warn_at and time.monotonic() > warn_at:
                self.get_logger().warning(
                    f"state 1 held: {matched} of lockstep_readers {wanted} readers of "
                    "joint_states matched")
                warn_at = 0.0
            time.sleep(READERS_POLL_S)

    def _pause_if_due(self) -> None:
        """``pause_at_cycle``: pause once the state of that cycle is out."""
        if self._sim.cycle == self._params.current.pause_at_cycle:
            self._paused = True

    def _take_answer(self, until: float) -> None:
        """Take commands until the one answering the pending state is in, or until the
        monotonic time ``until``; then publish ``/clock`` if due. In real time the first
        ``answer_poll`` seconds poll (`lwr_sim.answer_wait`), if the last state was answered:
        a simulator nobody answers does not spin. (Lockstep sleeps: a 4 s lockstep demo took
        as long with the poll as without, docs/performance.md.)"""
        poll_s = (self._params.current.answer_poll
                  if self._answered and not self.lockstep else 0.0)
        wait_for_answer(self._take, self._accept, until, min(until, time.monotonic() + poll_s),
                        self._stopped)
        if _due(self._sim.cycle, self._params.current.clock_decimation, 1):
            self._pub_clock.publish(Clock(clock=self._stamp_msg()))

    def _accept(self, msg: bytes) -> bool:
        """One taken command to the link; True if it answers the pending state."""
        return self._on_command(msg, self._link_time())

    def _stopped(self) -> bool:
        return self._stop.is_set() or not self.context.ok()

    def _take_repeats(self, until: float) -> None:
        """Sleep until the slot (monotonic ``until``), then take what else came: repeated or
        late answers, each counted by the link (its latency as of now, at most a cycle more
        than on arrival: it was late already).

        Why a sleep: nothing is due before the slot, and a wait on the subscription builds
        and tears down its wait set each time: at 1 kHz a sleep and a 0.4 ms rest cost 20-32
        µs of CPU an iteration, the wait set and the rest 39-71 (``python -m
        tools.bench_wait``, docs/performance.md)."""
        remaining = until - time.monotonic()
        if remaining > 0.0:
            time.sleep(remaining)
        for _ in range(REPEATS_MAX):  # a flood of datagrams cannot hold the cycle here
            msg = self._take(0.0)
            if msg is None:
                break
            self._on_command(msg, self._link_time())

    def _close_cycle(self) -> CycleDecision:
        """Close the cycle and step the physics with the torque the link decides (`SimCycle`)."""
        with self._lock:
            decision = self._sim.close(self._link_time())
            self._answered = decision.answered
            self._observation = self._observe_if_needed()
            if self._krc is not None:
                self._prepare_datagram()
        if self._record_base is None and decision.answered:
            self._record_base = self._counters()  # the loop is closed: measure from here
        if self._record_base is not None and not self.lockstep:
            self.record.cycle_closed(decision.mode is Mode.COMMAND, time.monotonic())
        return decision

    def _log_mode(self, mode: Mode, reason: str) -> None:
        # rclpy forbids one call site logging at two severities: one call per level.
        if mode is Mode.COMMAND:
            self.get_logger().info("FRI link -> COMMAND")
        else:
            self.get_logger().error(f"FRI link -> {mode.name} ({reason})")

    def _wait_turn(self) -> bool:
        """Block while paused; True when a cycle may run (one per ``~/step`` while paused)."""
        while self._paused and not self._stop.is_set():
            if self._steps_requested > 0:
                self._steps_requested -= 1
                return True
            self._running.wait(0.05)
            self._running.clear()
            if not self._paused:
                return False
        return not self._stop.is_set()

    def _link_time(self) -> float:
        """The time the link measures latency in: simulated in lockstep, wall otherwise."""
        if self.lockstep:
            return self._sim.cycle * self._params.current.cycle_time
        return time.monotonic()

    def _publish_state(self) -> None:
        r = self._sim.sample
        stamp = self._sim.stamp
        with self._lock:
            now = self._link_time()
            self._sim.state_sent(now)
            if self._krc is not None:  # the loop's datagram first, the observers' copy after
                self._krc.send()
        self._pub_state.publish(self._state_encoder.encode(*stamp, r.q, r.qd, r.tau_msr))
        if self.lockstep and self._krc is None:
            # State 0 goes out as the node starts: if no reader was matched yet, nobody can
            # answer it, and its cycle is not waited for (the first ~/step of a run took
            # lockstep_timeout, 1 s). Later states wait as ever, read or not: the simulated
            # time of a lockstep system does not run ahead of a controller still starting.
            self._unheard = (self._sim.cycle == 0
                             and self._pub_state.get_subscription_count() == 0)
        if self._record_base is not None and not self.lockstep:
            self.record.state_sent(now)
        self._publish_observers()

    def _prepare_datagram(self) -> None:
        """The KRC's datagram of the state about to go out, built whenever that state is set:
        as the cycle closes, and at a reset (call with the lock held).

        Not at the slot: its model work (M, G, the Jacobian; about 70 µs at 1 kHz here,
        docs/performance.md) delayed the state past its slot and took that time from the
        remote side's cycle. The statistics it carries are the link's as of the close; answers
        taken at the slot (`_take_repeats`) show in the next datagram's."""
        assert self._krc is not None
        self._krc.prepare(self._sim.stamp, self._sim.cycle * self._params.current.cycle_time,
                          self._sim.sample, self._sim.link.interface_statistics(),
                          braking=self._sim.link.mode is Mode.MONITOR)

    def _observe_if_needed(self) -> StepResult | None:
        """The full observation of the state about to go out, if one of its observers' topics
        needs it (call with the lock held, once the world has advanced).

        Taken as soon as the cycle closes, not with the state: the time until the next slot is
        idle, where after the state it delayed the simulator's take of the answer (on the
        contacts' cycle of each window, 90 µs on the mean latency; in contact, every cycle:
        docs/performance.md). The world does not change in between, but for a service call."""
        cycle = self._sim.cycle
        p = self._params.current
        if (_due(cycle, p.tool_pose_decimation, 2) or _due(cycle, p.contacts_decimation, 3)
                or (p.contacts_decimation and self._world.in_contact)):
            return self._world.observe()
        return None

    def _publish_observers(self) -> None:
        """The observers' topics of this cycle, right after its state, each at its own
        decimation; the contact topics carry their window's peak cycle (`PeakWindow`)."""
        cycle = self._sim.cycle
        p = self._params.current
        if _due(cycle, p.status_decimation, 0):
            self._pub_status.publish(self._status_msg(self._stamp_msg()))
        r, self._observation = self._observation, None
        if r is None:
            return
        if _due(cycle, p.tool_pose_decimation, 2):
            (x, y, z), (w, qx, qy, qz) = r.tool_position.tolist(), r.tool_quat_wxyz.tolist()
            self._pub_pose.publish(self._pose_encoder.encode(
                *self._sim.stamp, {"pose": (x, y, z, qx, qy, qz, w)}))
        if p.contacts_decimation:
            self._contacts.offer(cycle, r)
            if _due(cycle, p.contacts_decimation, 3):
                peak_cycle, peak = self._contacts.take() or (cycle, r)
                self._publish_contacts(*stamp_of(peak_cycle, self._sim.cycle_ns), peak)

    def _stamp_msg(self) -> Time:
        """This cycle's stamp as a message, built only for a topic that goes out (the
        decimated topics leave most cycles without one)."""
        sec, nanosec = self._sim.stamp
        return Time(sec=sec, nanosec=nanosec)

    def _status_msg(self, stamp: Time) -> LinkStatus:
        with self._lock:
            s = self._sim.link.status()
        msg = LinkStatus(
            mode=LinkStatus.MODE_COMMAND if s.mode is Mode.COMMAND else LinkStatus.MODE_MONITOR,
            quality=int(s.quality), braking=s.mode is Mode.MONITOR, reason=s.reason.value,
            last_fault=s.last_fault, cycles=s.cycles, answered=s.answered,
            consecutive_misses=s.consecutive_misses, total_misses=s.total_misses,
            bridged=s.bridged, late=s.late, duplicates=s.duplicates,
            unknown_stamps=s.unknown_stamps, rejected=s.rejected, saturated=s.saturated,
            faults=s.faults, answer_rate=s.answer_rate, miss_rate=s.miss_rate,
            latency_mean=reported(s.latency_mean), latency_p50=reported(s.latency_p50),
            latency_p99=reported(s.latency_p99), latency_max=reported(s.latency_max),
            jitter=reported(s.jitter),
        )
        msg.header.stamp = stamp
        msg.header.frame_id = BASE_FRAME
        return msg

    def _publish_contacts(self, sec: int, nanosec: int, r: StepResult) -> None:
        """The contact topics of the observation ``r``, stamped (sec, nanosec)."""
        robot = np.sum(r.link_wrenches, axis=0)
        for pub, wrench in ((self._pub_robot_wrench, robot),
                            (self._pub_phantom_wrench, r.phantom_wrench)):
            pub.publish(self._wrench_encoder.encode(sec, nanosec, {"wrench": wrench.tolist()}))
        self._pub_contact.publish(self._contact_encoder.encode(sec, nanosec, {
            "robot_contacts": r.robot_contacts, "phantom_power": float(r.phantom_power),
            "phantom_energy": float(r.phantom_energy),
            "phantom_displacement": r.phantom_displacement.tolist()}))

    def _on_command(self, raw: bytes, received: float) -> bool:
        """Hand one command, taken at ``received`` [s, the link's clock], to the link; True if
        it answers the pending state in time.

        The latency ends where the command was taken, before its decoding: where a KRC stamps
        a datagram's reception, and where the floor's round trip ends (`tools.bench_loops`).
        """
        stamp, tau, reason = self._decode(raw)
        with self._lock:
            if reason is not None:  # counted as rejected by the link, like a non-finite one
                verdict = self._sim.link.on_command(None, self._nan_command, 0.0)
            else:
                verdict = self._sim.link.on_command(stamp, tau, received)
            latency = self._sim.link.last_latency
        if (verdict in (CommandVerdict.ACCEPTED, CommandVerdict.LATE) and not self.lockstep
                and self._record_base is not None):
            self.record.command(latency)
        if verdict is CommandVerdict.REJECTED:
            self.get_logger().warning(f"torque command rejected ({reason or 'not finite'})",
                                      throttle_duration_sec=1.0)
        return verdict is CommandVerdict.ACCEPTED

    def _decode_dds(self, raw: bytes) -> Command:
        """A TorqueCommand's stamp and efforts in joint order, or why it is rejected."""
        try:
            msg = self._command_decoder.decode(raw)
        except CdrError as exc:
            return Command.rejected(f"not a TorqueCommand: {exc}")
        try:
            tau = self._order.values(msg.name, msg.effort)
        except JointNamesError as exc:
            return Command.rejected(str(exc))
        return Command(stamp=(msg.sec, msg.nanosec), tau=tau, reason=None)

    # --- services (executor thread) --------------------------------------------------------

    def _srv_reset(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        with self._lock:
            self._reset_link(self._world.reset())
        res.success, res.message = True, "world reset; FRI link back in MONITOR mode"
        return res

    def _srv_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self._paused = bool(req.data)
        self._running.set()
        res.success, res.message = True, "paused" if self._paused else "running"
        return res

    def _srv_step(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        if not self._paused:
            res.success, res.message = False, "not paused: call ~/pause with data=true first"
            return res
        self._steps_requested += 1
        self._running.set()
        res.success, res.message = True, "one cycle"
        return res

    def _srv_phantom(
        self, req: SetPhantomPose.Request, res: SetPhantomPose.Response
    ) -> SetPhantomPose.Response:
        xyz = (req.position.x, req.position.y, req.position.z)
        return self._guarded(res, lambda: self._world.set_phantom_pose(Pose(xyz=xyz)),
                             f"phantom anchor at {xyz}")

    def _srv_push(self, req: ApplyPush.Request, res: ApplyPush.Response) -> ApplyPush.Response:
        f, t = req.wrench.force, req.wrench.torque
        wrench = (f.x, f.y, f.z, t.x, t.y, t.z)
        return self._guarded(
            res, lambda: self._world.apply_push(req.link, wrench, req.duration),
            f"push on {req.link} for {req.duration} s",
        )

    def _guarded(self, res: Any, action: Callable[[], None], done: str) -> Any:
        """Run a world change under the lock; a bad request gets the world's reason."""
        try:
            with self._lock:
                action()
        except (WorldError, SceneError) as exc:
            res.success, res.message = False, str(exc)
            self.get_logger().warning(f"refused: {exc}")
        else:
            res.success, res.message = True, done
        return res


def _due(cycle: int, decimation: int, phase: int) -> bool:
    """A topic with this decimation goes out at this cycle (0: never); each topic at its own
    ``phase`` of the window, so that they do not all load the same cycle."""
    return decimation > 0 and cycle % decimation == phase % decimation


def _lockstep_runs_flat_out(node: LwrSimNode) -> str | None:
    return "clock_mode lockstep runs as fast as the controller answers" if node.lockstep else None


def _finish(node: LwrSimNode) -> None:
    node.stop()
    node.write_record()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run lwr_sim lwr_sim``."""
    run_cycle_node(LwrSimNode, NODE_NAME, args, before_destroy=_finish,
                   priority_waived=_lockstep_runs_flat_out)
