"""The simulator's per-cycle order, once, for the node and for the offline runner.

Why one class: `lwr_sim.sim_node` and `saip_experiments.offline` must step the same plant
with the same torques at the same cycles, and they used to hold two copies of this order.
Each cycle:

1. ``close``: the FRI link ends the cycle (`FriLink.tick`: was the pending state answered in
   time, else the held command or the brakes), and the world advances one cycle with the
   torque the link decided;
2. ``state_sent``: the next state, stamped with the simulated time of its cycle, is registered
   with the link; commands answering it arrive in between (`FriLink.on_command`).

Stamps are exact integer nanoseconds (no ``rclpy.time.Time`` on the 1 kHz path); no ROS here.
"""

from __future__ import annotations

from lwr_sim.fri import CycleDecision, FriLink
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import JointSample, StepResult, World
from saip_common.stamps import NS_PER_S


def stamp_of(cycle: int, cycle_ns: int) -> tuple[int, int]:
    """Simulated time of a cycle as a stamp (sec, nanosec)."""
    return divmod(cycle * cycle_ns, NS_PER_S)


class SimCycle:
    """A world and its FRI link, stepped in the order above from a reset state."""

    def __init__(self, world: World, params: SimParameters, start: StepResult) -> None:
        self.world = world
        self.link = FriLink(params, world.joint_limits)
        self.cycle = 0  # of the state to send next (or just sent)
        self.sample = JointSample(q=start.q, qd=start.qd, tau_msr=start.tau_msr)
        self.cycle_ns = round(params.cycle_time * NS_PER_S)
        self.stamp = stamp_of(0, self.cycle_ns)  # of this cycle's state, once a cycle

    def close(self, now: float) -> CycleDecision:
        """End the cycle at ``now`` [s, the link's clock] and advance the world one cycle."""
        decision = self.link.tick(now, self.sample.q, self.sample.qd)
        self.sample = self.world.advance(decision.tau, braking=decision.braking)
        self.cycle += 1
        self.stamp = stamp_of(self.cycle, self.cycle_ns)
        return decision

    def state_sent(self, now: float) -> tuple[int, int]:
        """Register this cycle's state, sent at ``now`` [s]; its stamp."""
        self.link.state_sent(self.stamp, now)
        return self.stamp
