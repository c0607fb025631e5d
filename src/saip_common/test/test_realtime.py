"""The real-time settings reach every thread, and a refused one is a warning, not a crash.

Each case runs in a child process: a SCHED_FIFO or pinned test process would change how the
rest of the suite runs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from saip_common.realtime import RealtimeParameters
from saip_common.schema import ParameterError

CHILD = textwrap.dedent("""
    import json, os, sys, threading
    from saip_common.realtime import RealtimeParameters, apply_realtime
    if {drop_root}:
        os.setgid(65534); os.setuid(65534)  # nobody: no CAP_SYS_NICE, a small memlock limit
    gate = threading.Event()
    worker = threading.Thread(target=gate.wait, daemon=True)  # started before, as DDS's
    worker.start()
    report = apply_realtime(RealtimeParameters(**{params}))
    tids = [int(t) for t in os.listdir("/proc/self/task")]
    print(json.dumps({{
        "priority": report.priority, "cpus": report.cpus, "threads": report.threads,
        "warnings": report.warnings, "dma_latency_us": report.dma_latency_us,
        "policies": sorted({{os.sched_getscheduler(t) for t in tids}}),
        "affinities": sorted({{tuple(sorted(os.sched_getaffinity(t))) for t in tids}}),
    }}))
    gate.set()
""")


def run_code(code: str) -> dict[str, object]:
    """Run ``code`` in a child process; its last line of output, as JSON."""
    source = str(Path(__file__).resolve().parents[1])  # this tree's saip_common, not install/
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([source, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60, env=env)
    return json.loads(out.stdout.splitlines()[-1])


def run_child(params: dict[str, object], drop_root: bool = False) -> dict[str, object]:
    return run_code(CHILD.format(params=params, drop_root=drop_root))


def fifo_permitted() -> bool:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except PermissionError:
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


def test_out_of_range_settings_are_refused_by_the_schema() -> None:
    for bad in ({"thread_priority": 100}, {"cpu_affinity": -2}, {"timer_slack": -1}):
        with pytest.raises(ParameterError):
            RealtimeParameters(**bad)


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
def test_priority_and_cpu_reach_every_thread_started_before() -> None:
    cpu = min(os.sched_getaffinity(0))
    got = run_child({"thread_priority": 10, "cpu_affinity": cpu, "lock_memory": False,
                     "cpu_dma_latency": 0})
    assert got["warnings"] == []
    assert got["dma_latency_us"] == 0
    assert got["priority"] == 10 and got["threads"] >= 2
    assert got["policies"] == [os.SCHED_FIFO]
    assert got["affinities"] == [[cpu]]


def test_a_cpu_outside_the_cpu_set_is_a_warning_and_no_pinning() -> None:
    got = run_child({"thread_priority": 0, "cpu_affinity": 1023, "lock_memory": False,
                     "cpu_dma_latency": -1})
    assert len(got["warnings"]) == 1 and "cpu_affinity 1023" in got["warnings"][0]
    assert got["affinities"] == [sorted(os.sched_getaffinity(0))]
    assert got["policies"] == [os.SCHED_OTHER]


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to drop to an unprivileged user")
def test_without_permission_the_node_runs_on_the_normal_scheduler() -> None:
    got = run_child({"thread_priority": 50, "cpu_affinity": -1, "lock_memory": True,
                     "cpu_dma_latency": 0},
                    drop_root=True)
    assert got["priority"] == 0
    assert got["policies"] == [os.SCHED_OTHER]  # all or none
    assert any("SCHED_FIFO 50 not permitted" in w for w in got["warnings"])
    assert any("cpu_dma_latency" in w for w in got["warnings"])
    assert got["dma_latency_us"] is None


STEP_DOWN = textwrap.dedent("""
    import json, os, threading
    from saip_common.realtime import step_down_priority
    if {priority}:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({priority}))
    else:  # whatever the test process runs under
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    got = {{}}
    def child():
        got["returned"] = step_down_priority()
        got["child"] = os.sched_getparam(0).sched_priority
        got["child_policy"] = os.sched_getscheduler(0)
    thread = threading.Thread(target=child)
    thread.start()
    thread.join()
    got["parent"] = os.sched_getparam(0).sched_priority
    print(json.dumps(got))
""")

EXECUTOR = textwrap.dedent("""
    import json, os, time, rclpy
    from saip_common.hot_loop import BackgroundExecutor
    from saip_common.realtime import RealtimeParameters, apply_realtime
    rclpy.init()
    node = rclpy.create_node("step_down_probe")
    apply_realtime(RealtimeParameters(thread_priority=10, lock_memory=False, cpu_dma_latency=-1))
    before = {int(t) for t in os.listdir("/proc/self/task")}
    background = BackgroundExecutor(node)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:  # the thread steps down as its first act
        added = {int(t) for t in os.listdir("/proc/self/task")} - before
        priorities = {t: os.sched_getparam(t).sched_priority for t in added}
        if 9 in priorities.values():
            break
        time.sleep(0.01)
    kept = sorted({os.sched_getparam(t).sched_priority for t in before})
    executor_thread = [t for t, p in priorities.items() if p == 9]
    def switches():  # the times the idle executor's thread woke up and waited again
        status = open(f"/proc/self/task/{executor_thread[0]}/status").read()
        return int(status.split("voluntary_ctxt_switches:")[1].split()[0])
    idle = switches()
    time.sleep(1.0)
    idle = switches() - idle
    background.shutdown()  # its guard condition wakes the thread: no timeout does
    deadline = time.monotonic() + 5.0  # the OS thread exits just after Python's join
    while (left := {int(t) for t in os.listdir("/proc/self/task")}) & set(executor_thread):
        if time.monotonic() > deadline:
            break
        time.sleep(0.01)
    print(json.dumps({"started": sorted(priorities.values()), "kept": kept,
                      "ended": not set(executor_thread) & left, "idle_wakes": idle}))
    node.destroy_node()
    rclpy.shutdown()
""")


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
@pytest.mark.parametrize(("priority", "expected"), [(50, 49), (1, 1)])
def test_a_thread_steps_one_fifo_priority_below_its_creator(priority: int, expected: int
                                                           ) -> None:
    got = run_code(STEP_DOWN.format(priority=priority))
    assert got == {"returned": expected, "child": expected, "child_policy": os.SCHED_FIFO,
                   "parent": priority}


def test_under_the_normal_scheduler_a_thread_stays_there() -> None:
    got = run_code(STEP_DOWN.format(priority=0))
    assert got == {"returned": 0, "child": 0, "child_policy": os.SCHED_OTHER, "parent": 0}


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
def test_the_background_executor_runs_below_the_cycle_idles_and_ends_at_shutdown() -> None:
    got = run_code(EXECUTOR)
    assert got["kept"] == [10]  # the cycle and the DDS threads
    assert 9 in got["started"] and 10 not in got["started"]
    assert got["ended"] is True
    # Idle, it waits: no timeout wakes it (polling would: 10 times in the second). The node's
    # own graph events (its endpoints matched late, under load) may wake it a few times: 3 in
    # one CI run's `colcon test`.
    assert got["idle_wakes"] <= 5
