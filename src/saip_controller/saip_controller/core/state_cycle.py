"""The controller's per-state rules, once, for the node and for the offline runner.

Why one class: the node (`saip_controller.controller_node`) and the offline runner
(`saip_experiments.offline`) must give the same torques for the same states. They used to hold two
copies of these rules, which drifted. What is here: the stamp and session rules, the
parameter swap at the cycle boundary, the target choice (setpoints in arrival order, held
pose on a new session) and an operator's tank refill. What is not: decoding, message checks,
publishing, logging.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .parameters import SaipParameters
from .robot_model import RobotModel
from .saip_step import SaipController, SaipOutput, SaipTarget
from .trajectory import Plan, TargetFollower


class Session(NamedTuple):
    """Where a state's stamp falls in the stream; stamps [ns], times [s] of any monotonic
    clock. (Records of the 1 kHz path are named tuples: half a frozen dataclass' cost.)

    Stamps newer by at most the state timeout continue the session, however long the gap in
    time (a paused lockstep simulator). Otherwise, within a live stream, a stamp not newer is
    a reordered or repeated state (``out_of_order``); after a silence longer than the timeout
    (a restarted or reconnected robot, ``resumed``), or with a jump, a new session starts.
    """

    first: bool
    continuous: bool
    resumed: bool
    out_of_order: bool
    stamp_step_ns: int

    @property
    def restarted(self) -> bool:
        """A new session after an earlier one (not the very first state)."""
        return not (self.first or self.continuous)


class CycleResult(NamedTuple):
    """One state's step: the output, and the target it was computed for."""

    output: SaipOutput
    target: SaipTarget


class StateCycle:
    """`SaipController` behind the rules that decide what each state is stepped with.

    ``submit`` and ``request_tank_reset`` may be called from another thread than ``session``
    and ``step`` (the node's callbacks): the inbox is a deque, whose append and popleft are
    atomic, and the refill a flag.
    """

    def __init__(self, model: RobotModel, parameters: SaipParameters) -> None:
        self.model = model
        self.controller = SaipController(model, parameters)
        self.applied = parameters  # the set the last step used
        self._follower = TargetFollower(model)
        self._inbox: deque[Plan] = deque()
        self._last_stamp_ns: int | None = None
        self.last_state_time: float | None = None  # [s], of the last stepped state
        self._tank_reset_requested = False

    @property
    def setpoints_waiting(self) -> bool:
        """Setpoints submitted since the last step."""
        return bool(self._inbox)

    def submit(self, plan: Plan) -> None:
        """An accepted setpoint; it takes effect at the next step, in arrival order."""
        self._inbox.append(plan)

    def request_tank_reset(self) -> None:
        """Refill every tank to ``tank_energy_initial`` at the next step's boundary, as a
        parameter change applies: never in the middle of a step."""
        self._tank_reset_requested = True

    def session(self, stamp_ns: int, now: float, state_timeout: float) -> Session:
        """Place a state's stamp [ns], received at ``now`` [s], in the stream (`Session`)."""
        first = self._last_stamp_ns is None
        step_ns = 0 if first else stamp_ns - self._last_stamp_ns
        timeout_ns = round(state_timeout * 1e9)
        resumed = (self.last_state_time is not None
                   and now - self.last_state_time > state_timeout)
        return Session(first=first, continuous=not first and 0 < step_ns <= timeout_ns,
                       resumed=resumed,
                       out_of_order=not (first or resumed) and -timeout_ns <= step_ns <= 0,
                       stamp_step_ns=step_ns)

    def step(self, session: Session, stamp_ns: int, now: float, q: NDArray[np.float64],
             qd: NDArray[np.float64], parameters: SaipParameters) -> CycleResult:
        """Step one accepted (not ``out_of_order``) state: q [rad], qd [rad/s]."""
        if parameters is not self.applied:  # a change takes effect at this cycle boundary
            self.controller.set_parameters(parameters)
            self.applied = parameters
        if self._tank_reset_requested:  # after the swap: the new initial energies apply
            self._tank_reset_requested = False
            self.controller.reset_tanks()
        if not session.continuous:
            # First state, a new session, or the robot's clock jumped: book no command the
            # robot never got, and hold the pose found now instead of pulling towards an old
            # target. A setpoint sent while the stream was away (or before the first state)
            # is still in the inbox, as fresh as any, and takes over below.
            self._follower.hold(SaipTarget(self.model.compute(q, qd).H_t0))
            self.controller.forget_last_command()
        self._last_stamp_ns, self.last_state_time = stamp_ns, now
        while self._inbox:
            self._follower.submit(self._inbox.popleft(), stamp_ns)
        target = self._follower.target(stamp_ns, q, qd, parameters.setpoint_timeout)
        return CycleResult(output=self.controller.step(q, qd, target, parameters.control_period),
                           target=target)
