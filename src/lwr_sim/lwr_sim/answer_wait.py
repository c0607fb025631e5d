"""How the simulator's cycle thread waits for the answer to its state: it polls, then sleeps.

Why poll: the answer comes a few hundred µs after the state, and a CPU that halts meanwhile
costs this VM tens of µs to wake, with its caches to refill. Polling for the first
``answer_poll`` seconds (`lwr_sim.sim_parameters`) cut the live loop's latency p50 in 8 of 9
pairs of runs against sleeping at once, by a median 32 µs (docs/performance.md, "The simulator
polls for its answer"). The poll yields the CPU between takes: the middleware thread that brings the
answer runs on the same CPU, at the same priority. No ROS import here: the node passes its
take, its clock and its stop test.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import TypeVar

Message = TypeVar("Message")


def wait_for_answer(
    take: Callable[[float], Message | None],
    accept: Callable[[Message], bool],
    until: float,
    poll_until: float,
    stopped: Callable[[], bool],
    clock: Callable[[], float] = time.monotonic,
    idle: Callable[[], None] = os.sched_yield,
) -> bool:
    """Hand every message ``take(timeout_s)`` gives to ``accept`` until it accepts one (True),
    or until the ``clock`` reaches ``until`` or ``stopped()`` (False), whatever else keeps
    coming: a flood of messages that do not answer cannot hold the cycle past ``until``.
    Before ``poll_until`` a take does not wait (``idle`` between two); after it, one take
    waits for the rest."""
    while True:
        now = clock()
        polling = now < poll_until
        msg = take(0.0 if polling else max(0.0, until - now))
        if msg is not None and accept(msg):
            return True
        if msg is None and polling:
            idle()
        elif clock() >= until or stopped():
            return False
