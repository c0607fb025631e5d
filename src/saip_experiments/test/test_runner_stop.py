"""A real-time run ends with the simulator: its loop record, the run's loop figures, must not
count the cycles nobody answered while the controller, stopped first, shut down."""

from __future__ import annotations

from pathlib import Path

import pytest

from saip_experiments.processes import ProcessGroup, RosProcess
from saip_experiments.runner import _end_loop

# Stands in for a node: runs until SIGINT, then exits 0 as a node does.
IDLE = ["sh", "-c", "trap 'exit 0' INT; echo ready; while :; do sleep 0.05; done"]


def idle(procs: ProcessGroup, name: str) -> RosProcess:
    """A stand-in node, once it handles SIGINT (a signal before its trap would kill it)."""
    proc = procs.start(name, IDLE)
    proc.wait_for_output("ready")
    return proc


def test_in_real_time_the_simulator_is_stopped_and_the_rest_left_running(tmp_path: Path
                                                                          ) -> None:
    with ProcessGroup(tmp_path) as procs:
        loop = [idle(procs, "lwr_fri"), idle(procs, "lwr_sim"), idle(procs, "saip_controller")]
        _end_loop(loop, lockstep=False)
        assert [p.running() for p in loop] == [True, False, True]


def test_in_lockstep_every_process_is_left_to_the_group(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs:
        loop = [idle(procs, "lwr_sim"), idle(procs, "saip_controller")]
        _end_loop(loop, lockstep=True)
        assert all(p.running() for p in loop)


def test_a_process_that_died_during_the_run_fails_it_with_its_output(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs:
        dead = procs.start("saip_controller", ["sh", "-c", "echo cycle failed; exit 1"])
        dead.wait()
        with pytest.raises(RuntimeError, match="saip_controller died during the run:\ncycle"):
            _end_loop([idle(procs, "lwr_sim"), dead], lockstep=False)


def test_a_simulator_that_does_not_stop_cleanly_fails_the_run(tmp_path: Path) -> None:
    """Its loop record, written at a clean stop, may then be missing or cut short."""
    with ProcessGroup(tmp_path) as procs:
        loop = [procs.start("lwr_sim", ["sleep", "60"]), idle(procs, "saip_controller")]
        with pytest.raises(RuntimeError, match="lwr_sim did not stop cleanly"):
            _end_loop(loop, lockstep=False)
