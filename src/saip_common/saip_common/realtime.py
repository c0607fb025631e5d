"""Real-time settings of a 1 kHz node, applied by the node itself at start-up.

Why: the loop holds FRI command mode only when its two ends are not preempted by the rest of
the machine and do not pay a cross-CPU wake-up per message (docs/performance.md). A plain
``ros2 run`` has no ``chrt`` or ``taskset`` in front of it, so the node applies the equivalent
of ros2_control's ``controller_manager`` settings (``thread_priority``, ``cpu_affinity``,
``lock_memory``) to every thread it has, its DDS threads included: they are already running
when the parameters are read, so setting the main thread alone would leave the middleware's
receive threads, which wake the cycle, under the normal scheduler on any CPU. Threads started
later inherit the settings. Where the system refuses a setting, the node says so once, as a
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
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeParameters:
    """The real-time settings shared by both loop nodes (construction validates)."""

    thread_priority: int = param(
        50, ParamType.INTEGER, "1",
        "SCHED_FIFO priority of every thread of the node (the cycle, its DDS threads, the "
        "executor), as ros2_control's controller_manager thread_priority; 0: the normal "
        "scheduler.", minimum=0, maximum=99, read_only=True)
    cpu_affinity: int = param(
        -1, ParamType.INTEGER, "CPU",
        "CPU every thread of the node runs on (both loop ends on one CPU spare a cross-CPU "
        "wake-up per message, docs/performance.md); -1: any CPU.",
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
    if params.cpu_affinity >= 0:
        allowed = os.sched_getaffinity(0)
        if params.cpu_affinity in allowed:
            _for_each(tids, lambda tid: os.sched_setaffinity(tid, {params.cpu_affinity}))
        else:
            warnings.append(f"cpu_affinity {params.cpu_affinity} is not among this process' "
                            f"CPUs {sorted(allowed)}: running on any of them")
    priority = 0
    if params.thread_priority > 0:
        fifo = os.sched_param(params.thread_priority)
        try:
            _for_each(tids, lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, fifo))
            priority = params.thread_priority
        except PermissionError:  # all or none: a half-real-time process starves its own threads
            normal = os.sched_param(0)
            _for_each(tids, lambda tid: os.sched_setscheduler(tid, os.SCHED_OTHER, normal))
            warnings.append(f"SCHED_FIFO {params.thread_priority} not permitted (needs root, "
                            "CAP_SYS_NICE or an rtprio limit): normal scheduler")
    libc = _libc()
    if params.timer_slack > 0:
        libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(params.timer_slack), 0, 0, 0)
    memory_locked = False
    if params.lock_memory:
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            memory_locked = True
        else:
            code = ctypes.get_errno()
            warnings.append(f"lock_memory: mlockall failed ({errno.errorcode.get(code, code)}; "
                            "raise the memlock limit): memory not locked")
    if warn is not None:
        for line in warnings:
            warn(line)
    return RealtimeReport(priority=priority, cpus=tuple(sorted(os.sched_getaffinity(0))),
                          threads=len(tids), memory_locked=memory_locked,
                          warnings=tuple(warnings))
