"""The simulator's per-cycle order (`lwr_sim.sim_cycle`), shared by the node and the offline
runner: the link closes the cycle, the world advances with the torque the link decided, the
next state goes out stamped with its cycle's simulated time."""

from __future__ import annotations

import numpy as np

from lwr_sim.fri import CommandVerdict, Mode
from lwr_sim.sim_cycle import SimCycle, stamp_of
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World

T = 0.001


def test_stamps_are_the_cycles_simulated_time_in_exact_nanoseconds() -> None:
    assert stamp_of(0, 1_000_000) == (0, 0)
    assert stamp_of(1_234_567, 1_000_000) == (1234, 567_000_000)


def test_an_unanswered_start_brakes_and_an_answered_cycle_applies_its_torque() -> None:
    params = SimParameters()
    world = World(params)
    sim = SimCycle(world, params, world.reset())
    assert sim.state_sent(0.0) == (0, 0)
    decision = sim.close(T)
    assert (decision.answered, decision.braking, sim.cycle) == (False, True, 1)
    np.testing.assert_array_equal(sim.sample.q, world.observe().q)
    k = 1
    while decision.mode is not Mode.COMMAND:  # answered in time from now on
        assert k < 2 * params.quality_window + params.command_mode_entry_cycles
        stamp = sim.state_sent(k * T)
        assert stamp == (0, k * 1_000_000)
        assert sim.link.on_command(stamp, np.full(7, 0.5), k * T + 1e-4) is \
            CommandVerdict.ACCEPTED
        decision = sim.close((k + 1) * T)
        assert decision.answered
        k += 1
    assert not decision.braking
    np.testing.assert_array_equal(decision.tau, np.full(7, 0.5))
    np.testing.assert_array_equal(world.observe().tau_msr, sim.sample.tau_msr)
