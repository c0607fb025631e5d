"""Real-time settings of a 1 kHz node, applied by the node itself at start-up.

Why: the loop holds FRI command mode only when its two ends are not preempted by the rest of
the machine and do not pay a cross-CPU wake-up per message (docs/performance.md). A plain
``ros2 run`` has no ``chrt`` or ``taskset`` in front of it, so the node applies the equivalent
of ros2_control's ``controller_manager`` settings (``thread_priority``, ``cpu_affinity``,
``lock_memory``) to every thread it has, its DDS threads included: they are already running
when the parameters are read, so setting the main thread alone would leave the middleware's
receive threads, which wake the cycle, under the normal scheduler on any CPU. Threads started
later inherit the settings; the executor's thread then steps one priority down
(`step_down_priority`). Where the system refuses a setting, the node says so once, as a
warning, and runs anyway. No ROS import here.
"""

from __future__ import annotations

import ctypes
import errno
import os
from collections.abc import Callable
from dataclasses import dataclass

from saip_common.schema import ParamType, Schema, param

_PR_SET_TIMERSLACK = 29
CPU_DMA_LATENCY = "/dev/cpu_dma_latency"
# The PM QoS request lives as long as its file stays open: one per process, kept here.
_dma_latency_request: int | None = None
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeParameters:
    """The real-time settings shared by both loop nodes (construction validates)."""

    thread_priority: int = param(
        50, ParamType.INTEGER, "1",
        "SCHED_FIFO priority of the node's cycle and DDS threads, as ros2_control's "
        "controller_manager thread_priority; its executor (services, parameters, setpoints) "
        "runs one below, so a callback no longer keeps the cycle off its CPU (keep it >= 2); "
        "0: the normal scheduler.",
        minimum=0, maximum=99, read_only=True)
    cpu_affinity: int = param(
        -1, ParamType.INTEGER, "CPU",
        "CPU every thread of the node runs on; -1: any CPU. config/ puts the simulator on 0 and "
        "the controller on 1, the placement make bench measured best (docs/performance.md).",
        minimum=-1, maximum=1023, read_only=True)
    timer_slack: int = param(
        1, ParamType.INTEGER, "ns",
        "Timer slack of the cycle thread (prctl PR_SET_TIMERSLACK; Linux default 50 000 ns "
        "delays every timed wait of the normal scheduler by up to that much; SCHED_FIFO "
        "threads have none); 0: leave the system's.", minimum=0, maximum=50_000_000,
        read_only=True)
    lock_memory: bool = param(
        True, ParamType.BOOL, "",
        "Lock the process' memory in RAM (mlockall), so no page fault stalls a cycle, as "
        "ros2_control's lock_memory.", read_only=True)
    cpu_dma_latency: int = param(
        0, ParamType.INTEGER, "µs",
        "Wake-up latency the CPUs' idle states may have while the node runs (Linux PM QoS, "
        "/dev/cpu_dma_latency, as cyclictest sets it): 0 keeps idle CPUs out of deep idle "
        "states where a cpuidle driver has them (a lab PC); the 2-vCPU VM of "
        "docs/performance.md has none, and there it made no difference; it applies to the "
        "whole machine while the node runs, and costs power; -1: leave the system's.",
        minimum=-1, maximum=10_000_000, read_only=True)

    def __post_init__(self) -> None:
        SCHEMA.check(self)


SCHEMA: Schema[RealtimeParameters] = Schema(RealtimeParameters)


@dataclass(frozen=True)
class RealtimeReport:
    """What `apply_realtime` achieved: what a node logs and a benchmark records."""

    priority: int  # SCHED_FIFO priority in force, 0 = normal scheduler
    cpus: tuple[int, ...]  # CPUs the threads may run on
    threads: int  # threads the settings were applied to
    memory_locked: bool
    dma_latency_us: int | None  # the idle-state latency requested, None: the system's
    warnings: tuple[str, ...]  # one line per refused setting


def _threads() -> list[int]:
    return [int(tid) for tid in os.listdir("/proc/self/task")]


def _for_each(tids: list[int], action: Callable[[int], None]) -> None:
    for tid in tids:
        try:
            action(tid)
        except ProcessLookupError:  # the thread ended since it was listed
            continue


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None, use_errno=True)


def apply_realtime(
    params: RealtimeParameters, warn: Callable[[str], None] | None = None
) -> RealtimeReport:
    """Apply the settings to every thread of this process (call from the cycle thread).

    A refused setting (no permission, a CPU outside this process' CPU set) is reported in the
    returned warnings and passed to ``warn``; the node runs on without it.
    """
    warnings: list[str] = []
    tids = _threads()
    _pin(tids, params.cpu_affinity, warnings)
    priority = _schedule(tids, params.thread_priority, warnings)
    libc = _libc()
    if params.timer_slack > 0:
        libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(params.timer_slack), 0, 0, 0)
    memory_locked = params.lock_memory and _lock_memory(libc, warnings)
    dma_latency = None
    if params.cpu_dma_latency >= 0:
        if _request_dma_latency(params.cpu_dma_latency):
            dma_latency = params.cpu_dma_latency
        else:
            warnings.append(f"cpu_dma_latency: {CPU_DMA_LATENCY} not writable (needs root): "
                            "idle CPUs keep the system's wake-up latency")
    for line in warnings if warn is not None else ():
        warn(line)
    return RealtimeReport(priority=priority, cpus=tuple(sorted(os.sched_getaffinity(0))),
                          threads=len(tids), memory_locked=memory_locked,
                          dma_latency_us=dma_latency, warnings=tuple(warnings))


def step_down_priority() -> int:
    """Put the calling thread one SCHED_FIFO priority below the one it inherited; the priority
    in force, 0 under the normal scheduler. At 1 it stays 1: a callback then holds the cycle
    off its CPU again, as before this step (docs/performance.md).

    For a node's background executor: the cycle thread and the DDS threads that wake it must
    preempt a service or setpoint callback, and the callback must still preempt other
    processes' work below the loop (the recorder at 40)."""
    if os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK != os.SCHED_FIFO:  # (chrt -R)
        return 0
    priority = os.sched_getparam(0).sched_priority
    if priority > 1:
        priority -= 1
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    return priority


def _pin(tids: list[int], cpu: int, warnings: list[str]) -> None:
    if cpu < 0:
        return
    allowed = os.sched_getaffinity(0)
    if cpu in allowed:
        _for_each(tids, lambda tid: os.sched_setaffinity(tid, {cpu}))
    else:
        warnings.append(f"cpu_affinity {cpu} is not among this process' CPUs "
                        f"{sorted(allowed)}: running on any of them")


def _schedule(tids: list[int], priority: int, warnings: list[str]) -> int:
    """SCHED_FIFO ``priority`` for every thread, or none of them; the priority in force."""
    if priority <= 0:
        return 0
    fifo = os.sched_param(priority)
    try:
        _for_each(tids, lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, fifo))
    except PermissionError:  # all or none: a half-real-time process starves its own threads
        normal = os.sched_param(0)
        _for_each(tids, lambda tid: os.sched_setscheduler(tid, os.SCHED_OTHER, normal))
        warnings.append(f"SCHED_FIFO {priority} not permitted (needs root, CAP_SYS_NICE or "
                        "an rtprio limit): normal scheduler")
        return 0
    return priority


def _lock_memory(libc: ctypes.CDLL, warnings: list[str]) -> bool:
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
        return True
    code = ctypes.get_errno()
    warnings.append(f"lock_memory: mlockall failed ({errno.errorcode.get(code, code)}; raise "
                    "the memlock limit): memory not locked")
    return False


def _request_dma_latency(latency_us: int) -> bool:
    """Hold a PM QoS request for ``latency_us`` for the rest of the process' life."""
    global _dma_latency_request  # noqa: PLW0603 - the request is the process' own resource
    try:
        fd = os.open(CPU_DMA_LATENCY, os.O_WRONLY)
    except OSError:
        return False
    os.write(fd, latency_us.to_bytes(4, "little", signed=True))
    if _dma_latency_request is not None:
        os.close(_dma_latency_request)
    _dma_latency_request = fd
    return True
