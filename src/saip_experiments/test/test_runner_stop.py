"""A real-time run ends with the simulator: its loop record, the run's loop figures, must not
count the cycles nobody answered while the controller, stopped first, shut down."""

from __future__ import annotations

from pathlib import Path

import pytest

from saip_experiments.processes import ProcessGroup
from saip_experiments.runner import _end_loop

IDLE = ["sleep", "60"]  # stands in for a node: a process that runs until it is stopped


def test_in_real_time_the_simulator_is_stopped_and_the_rest_left_running(tmp_path: Path
                                                                          ) -> None:
    with ProcessGroup(tmp_path) as procs:
        loop = [procs.start("lwr_fri", IDLE), procs.start("lwr_sim", IDLE),
                procs.start("saip_controller", IDLE)]
        _end_loop(loop, lockstep=False)
        assert [p.running() for p in loop] == [True, False, True]


def test_in_lockstep_every_process_is_left_to_the_group(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs:
        loop = [procs.start("lwr_sim", IDLE), procs.start("saip_controller", IDLE)]
        _end_loop(loop, lockstep=True)
        assert all(p.running() for p in loop)


def test_a_process_that_died_during_the_run_fails_it_with_its_output(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs:
        dead = procs.start("saip_controller", ["sh", "-c", "echo cycle failed; exit 1"])
        dead.wait()
        with pytest.raises(RuntimeError, match="saip_controller died during the run:\ncycle"):
            _end_loop([procs.start("lwr_sim", IDLE), dead], lockstep=False)
