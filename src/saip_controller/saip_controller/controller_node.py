"""The ``saip_controller`` node: one SAIP step per joint state, over DDS.

A thin shell around `saip_controller.core.state_cycle.StateCycle`, the per-state rules it
shares with the offline runner: every ``joint_states`` message is checked, run through the
step, and answered on ``torque_command`` with the state's stamp; the step's figures go out on
``~/state``, a summary on ``/diagnostics`` every ``diagnostics_period``. Setpoints come on
``~/target_pose``, ``~/target_joints`` and ``~/target_path`` (trajectories, sampled at each
state's stamp by `saip_controller.core.trajectory`); parameters are declared from the one
schema (`saip_controller.core.parameters`) and changed through the standard parameter services,
validated there and applied at the next cycle. The policy for every refused input is in the
README ("Failure behaviour").

The cycle runs in the main thread, which takes ``joint_states`` itself (`HotSubscription`) and
writes the diagnostics between two states; setpoints and parameter services run on an
executor in a background thread (docs/performance.md). With ``link:=fri_udp``
(`saip_controller.link`) the cycle takes the KRC's FRI 1.0 datagrams instead and answers each
with a ``tFriCmdData`` (`lwr_fri.endpoint`); ``joint_states``, ``torque_command`` and
``/lwr_sim/link_status`` then go out for observers, after the answer.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from lwr_description import BASE_FRAME, urdf_path
from lwr_fri.endpoint import Received
from saip_common.cdr import (
    CdrError,
    JointStateDecoder,
    JointStateView,
    StampedEncoder,
    TorqueCommandEncoder,
)
from saip_common.hot_loop import (
    CYCLE_QOS,
    PUBLISH_QOS,
    SETPOINT_QOS,
    GcPacer,
    HotSubscription,
    run_cycle_node,
)
from saip_common.joint_order import JointOrder
from saip_common.ros import ParameterBinding
from saip_common.stamps import NS_PER_S, stamp_ns
from saip_controller.core import SCHEMA, RobotModel, SaipParameters, SaipTarget
from saip_controller.core.state_cycle import CycleResult, StateCycle
from saip_controller.core.trajectory import Plan
from saip_controller.diagnostics import REPORT_SCHEMA, LoopStatistics
from saip_controller.fri_link import FriRemoteLink
from saip_controller.link import LINK_SCHEMA, require_gravity_by_robot
from saip_controller.messages import (
    RejectedInputError,
    check_reachable,
    joint_state_arrays,
    joint_trajectory_plan,
    pose_to_homogeneous,
    pose_trajectory_plan,
    pose_values,
    state_values,
)
from saip_msgs.msg import SaipState, TorqueCommand

NODE_NAME = "saip_controller"
STATE_WAIT_S = 0.1  # longest wait for a state before the loop looks at diagnostics and shutdown


class SaipControllerNode(Node):
    """Answers each joint state with a torque command computed by the SAIP step."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        fri_udp = ParameterBinding(self, LINK_SCHEMA).current.link == "fri_udp"
        self._params = ParameterBinding(
            self, SCHEMA, constraint=require_gravity_by_robot if fri_udp else None)
        p: SaipParameters = self._params.current
        urdf = Path(p.robot_description_file) if p.robot_description_file else urdf_path()
        self._model = RobotModel(urdf)
        self._order = JointOrder(self._model.joint_names)
        self._reach = self._model.reach_sphere()
        self._stats = LoopStatistics(self.get_name())
        self._report_period = ParameterBinding(self, REPORT_SCHEMA).current.diagnostics_period
        self._published_H_d0: np.ndarray | None = None  # the target of _target_pose
        self._target_pose: tuple[float, ...] = ()  # ~/state.target_pose, as pose_values gives it
        self._last_report_wall = time.monotonic()

        # The remote side of FRI itself (link fri_udp), or the joint_states reader (dds).
        self._fri: FriRemoteLink | None = FriRemoteLink(self) if fri_udp else None
        self._pub_command = self.create_publisher(TorqueCommand, "torque_command", PUBLISH_QOS)
        self._pub_state = self.create_publisher(SaipState, "~/state", PUBLISH_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", SETPOINT_QOS)
        # The per-cycle messages go raw (`saip_common.cdr`, docs/performance.md).
        self._states = (None if fri_udp else
                        HotSubscription(self, JointState, "joint_states", CYCLE_QOS, raw=True))
        self._state_decoder = JointStateDecoder(self._model.joint_names)
        self._command_encoder = TorqueCommandEncoder(self._model.joint_names)
        self._state_encoder = StampedEncoder(SaipState, self._model.joint_names, BASE_FRAME)
        self.create_subscription(PoseStamped, "~/target_pose", self._on_pose, SETPOINT_QOS)
        self.create_subscription(
            JointTrajectory, "~/target_joints", self._on_joints, SETPOINT_QOS
        )
        self.create_subscription(PathMsg, "~/target_path", self._on_path, SETPOINT_QOS)
        # The per-state rules (sessions, parameter swap, target choice); setpoints validated by
        # the callbacks (executor thread) go into its inbox. Built last: it loads the compiled
        # step (0.6 s, `core.compiled_step`) while discovery matches the endpoints above.
        self._cycle = StateCycle(self._model, p)
        self.create_service(Trigger, "~/reset_tanks", self._on_reset_tanks)
        self.get_logger().info(
            f"SAIP controller on {urdf.name}: E_max {p.e_max} J, P_max {p.p_max} W, "
            f"gravity by the {p.gravity_compensation.value}, tanks "
            f"{'on' if p.tanks_enabled else 'OFF'}, link {'fri_udp' if fri_udp else 'dds'}"
        )

    # --- the cycle -------------------------------------------------------------------------

    def run(self) -> None:
        """Answer states until shutdown; diagnostics between two states. Main thread."""
        self._warm_up()
        cycle = self._dds_cycle if self._fri is None else self._fri_cycle
        gc_pacer = GcPacer()
        try:
            while self.context.ok():
                if cycle():
                    gc_pacer.cycle_done()
                if time.monotonic() - self._last_report_wall >= self._report_period:
                    self._report()
        finally:
            gc_pacer.stop()

    def _dds_cycle(self) -> bool:
        """Take and answer one joint state, waiting up to `STATE_WAIT_S`; False if none came."""
        assert self._states is not None
        raw = self._states.take(STATE_WAIT_S)
        if raw is None:
            return False
        self._on_state(raw)
        return True

    def _fri_cycle(self) -> bool:
        """Take and answer one FRI measurement, waiting up to `STATE_WAIT_S`; False if none
        came (or only a session's first, which has no velocity)."""
        assert self._fri is not None
        got = self._fri.endpoint.receive(STATE_WAIT_S)
        if got is None or not self._fri.accept(got):
            return False
        self._on_measurement(got)
        return True

    def _warm_up(self) -> None:
        """One step and one report on scratch copies, before the first state.

        Why: under ``lock_memory`` every page is faulted in when first allocated, and the first
        step allocates OpenBLAS's buffers (13 ms here); the first percentile used to import
        numpy.ma (11 ms, `saip_common.percentiles`). On the first state, that left a gap the
        controller took for a resumed stream (a warning at every start); on the first report,
        one second in, it cost eleven states and command mode."""
        scratch = StateCycle(self._model, self._params.current)
        q = np.zeros(self._model.nv)
        session = scratch.session(0, time.monotonic(), self._params.current.state_timeout)
        out = scratch.step(session, 0, time.monotonic(), q, q, self._params.current).output
        self._command_encoder.encode(0, 0, out.tau_applied)
        stats = LoopStatistics(self.get_name())
        stats.cycle(out, 0.0)
        stats.report(1.0, 0.0, self._params.current.state_timeout)

    def destroy_node(self) -> None:
        """Release the socket or the hot subscription's wait set, then the node."""
        if self._fri is not None:
            self._fri.endpoint.close()
        if self._states is not None:
            self._states.destroy()
        super().destroy_node()

    def _on_state(self, raw: bytes) -> None:
        start = time.perf_counter()
        now = time.monotonic()
        try:
            msg = self._state_decoder.decode(raw)
        except CdrError as exc:
            self._refuse(RejectedInputError("state_malformed", f"not a JointState: {exc}"))
            return
        result = self._step_state(msg, now)
        if result is None:
            return
        self._pub_command.publish(self._command_encoder.encode(msg.sec, msg.nanosec,
                                                               result.output.tau_applied))
        self._publish_state(msg, result, time.perf_counter() - start)

    def _on_measurement(self, got: Received) -> None:
        """One FRI measurement: stepped, answered to the KRC, then the observers' copies."""
        start = time.perf_counter()
        now = time.monotonic()
        m = got.measurement
        sec, nanosec = divmod(m.stamp_ns, NS_PER_S)
        msg = JointStateView(sec=sec, nanosec=nanosec, frame_id=BASE_FRAME,
                             name=FriRemoteLink.names, position=m.q,
                             velocity=m.qd, effort=m.tau_msr)  # type: ignore[arg-type]
        fri = self._fri
        assert fri is not None  # the FRI cycle runs only with it
        result = self._step_state(msg, now)
        if result is None:  # refused: no answer, the KRC bridges the cycle or stops
            fri.refused()
            return
        tau = result.output.tau_applied
        fri.endpoint.answer(got, tau)
        compute_s = time.perf_counter() - start
        fri.publish(got, msg)
        self._pub_command.publish(self._command_encoder.encode(sec, nanosec, tau))
        self._publish_state(msg, result, compute_s)

    def _step_state(self, msg: JointStateView, now: float) -> CycleResult | None:
        """The step of one state, after the stream's rules; None if refused (counted)."""
        p = self._params.current
        stamp = stamp_ns(msg)  # 1 kHz: integer ns, no rclpy Time per state
        session = self._cycle.session(stamp, now, p.state_timeout)
        try:
            if session.out_of_order:
                raise RejectedInputError("state_out_of_order", f"stamp {stamp} ns not newer")
            q, qd = joint_state_arrays(msg, self._order)
        except RejectedInputError as exc:
            self._refuse(exc)
            return None
        if session.restarted:
            self._stats.state_restarts += 1
            then = ("taking the new setpoint" if self._cycle.setpoints_waiting
                    else "holding the pose")
            self.get_logger().warning(
                f"joint states {'resumed' if session.resumed else 'jumped'} (stamp step "
                f"{session.stamp_step_ns * 1e-9:.3f} s): {then}")
        return self._cycle.step(session, stamp, now, q, qd, p)

    def _publish_state(self, msg: JointStateView, result: CycleResult, compute_s: float
                       ) -> None:
        """The cycle's ``~/state``, and its figures into the diagnostics' window."""
        out, target = result.output, result.target
        if target.H_d0 is not self._published_H_d0:  # converted once per target, not per cycle
            self._target_pose = pose_values(target.H_d0)
            self._published_H_d0 = target.H_d0
        fields = state_values(out)
        fields["target_pose"] = self._target_pose
        fields["compute_time"] = compute_s
        self._pub_state.publish(self._state_encoder.encode(msg.sec, msg.nanosec, fields))
        self._stats.cycle(out, compute_s)

    # --- setpoints -------------------------------------------------------------------------

    def _on_pose(self, msg: PoseStamped, info: dict[str, int | None]) -> None:
        self._stats.setpoint_received("pose", info.get("publication_sequence_number"))
        try:
            if msg.header.frame_id not in ("", BASE_FRAME):
                raise RejectedInputError(
                    "setpoint_frame", f"frame {msg.header.frame_id!r} is not {BASE_FRAME!r}"
                )
            H_d0 = pose_to_homogeneous(msg.pose)
            check_reachable(H_d0, *self._reach)
            self._set_target(SaipTarget(H_d0))
        except RejectedInputError as exc:
            self._refuse(exc)

    def _on_joints(self, msg: JointTrajectory, info: dict[str, int | None]) -> None:
        self._stats.setpoint_received("joints", info.get("publication_sequence_number"))
        try:
            self._set_target(joint_trajectory_plan(msg, self._order, self._model.limits))
        except RejectedInputError as exc:
            self._refuse(exc)

    def _on_path(self, msg: PathMsg, info: dict[str, int | None]) -> None:
        self._stats.setpoint_received("path", info.get("publication_sequence_number"))
        try:
            self._set_target(pose_trajectory_plan(msg, *self._reach))
        except RejectedInputError as exc:
            self._refuse(exc)

    def _on_reset_tanks(self, _request: Trigger.Request, response: Trigger.Response
                        ) -> Trigger.Response:
        """An operator's refill, at the next cycle: it adds up to Σ tank_energy_initial to
        what the controller may deliver, so it is a service call, never a side effect."""
        self._cycle.request_tank_reset()
        self._stats.tank_refills += 1
        initial = list(self._params.current.tank_energy_initial)
        response.success, response.message = True, f"tanks refill to {initial} J at the next cycle"
        self.get_logger().info(f"tank refill requested: {initial} J")
        return response

    def _set_target(self, plan: Plan) -> None:
        self._stats.setpoints += 1
        self._cycle.submit(plan)

    # --- reporting -------------------------------------------------------------------------

    def _refuse(self, exc: RejectedInputError) -> None:
        self._stats.refuse(exc.kind)
        self.get_logger().warning(f"refused ({exc.kind}): {exc}", throttle_duration_sec=1.0)

    def _report(self) -> None:
        now = time.monotonic()
        p = self._params.current
        self._stats.rejected["parameter"] = self._params.rejected
        self._stats.parameter_changes = self._params.accepted
        last = self._cycle.last_state_time
        age = None if last is None else now - last
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self._stats.report(now - self._last_report_wall, age, p.state_timeout)
        if self._fri is not None:
            msg.status.append(self._fri.diagnostic_status(self.get_name()))
        self._last_report_wall = now
        self._pub_diag.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run saip_controller saip_controller``."""
    run_cycle_node(SaipControllerNode, NODE_NAME, args)
