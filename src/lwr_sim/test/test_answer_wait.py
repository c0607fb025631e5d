"""The simulator's wait for its answer: polls until the poll ends, then one waiting take."""

from __future__ import annotations

from lwr_sim.answer_wait import wait_for_answer


class FakeLink:
    """Messages that arrive at given times on a clock that only the takes and idles move."""

    def __init__(self, arrivals: list[tuple[float, str]], take_cost: float = 1e-6) -> None:
        self.now = 0.0
        self.arrivals = sorted(arrivals)
        self.take_cost = take_cost
        self.timeouts: list[float] = []
        self.idles = 0

    def clock(self) -> float:
        return self.now

    def take(self, timeout_s: float) -> str | None:
        self.timeouts.append(timeout_s)
        if self.arrivals and self.arrivals[0][0] <= self.now:
            self.now += self.take_cost
            return self.arrivals.pop(0)[1]
        if timeout_s > 0.0:  # a waiting take: up to the next arrival or its timeout, at most
            due = self.now + min(timeout_s, 0.1)  # 0.1 s (as `KrcUdpLink.take`)
            if self.arrivals and self.arrivals[0][0] <= due:
                self.now = self.arrivals[0][0]
                return self.arrivals.pop(0)[1]
            self.now = due
            return None
        self.now += self.take_cost
        return None

    def idle(self) -> None:
        self.idles += 1
        self.now += 2e-6


def wait(link: FakeLink, accepted: list[str], until: float, poll_until: float,
         stopped: bool = False) -> bool:
    def accept(msg: str) -> bool:
        accepted.append(msg)
        return msg == "answer"
    return wait_for_answer(link.take, accept, until, poll_until, lambda: stopped,
                           clock=link.clock, idle=link.idle)


def test_an_answer_within_the_poll_is_taken_without_a_waiting_take() -> None:
    link = FakeLink([(0.0002, "answer")])
    accepted: list[str] = []
    assert wait(link, accepted, until=0.001, poll_until=0.0004)
    assert accepted == ["answer"]
    assert all(t == 0.0 for t in link.timeouts) and link.idles > 10
    assert 0.0002 <= link.now < 0.00021  # taken within a poll's step of its arrival


def test_after_the_poll_one_take_waits_for_the_rest_of_the_cycle() -> None:
    link = FakeLink([(0.0007, "answer")])
    accepted: list[str] = []
    assert wait(link, accepted, until=0.001, poll_until=0.0004)
    waiting = [t for t in link.timeouts if t > 0.0]
    assert len(waiting) == 1 and 0.0005 < waiting[0] <= 0.0006
    assert link.now == 0.0007


def test_without_a_poll_the_first_take_waits() -> None:
    link = FakeLink([(0.0003, "answer")])
    accepted: list[str] = []
    assert wait(link, accepted, until=0.001, poll_until=0.0)
    assert link.timeouts == [0.001] and link.idles == 0


def test_messages_that_do_not_answer_are_handed_on_and_the_wait_goes_on() -> None:
    link = FakeLink([(0.0001, "repeat"), (0.0002, "rejected"), (0.0006, "answer")])
    accepted: list[str] = []
    assert wait(link, accepted, until=0.001, poll_until=0.0004)
    assert accepted == ["repeat", "rejected", "answer"]


def test_no_answer_by_the_deadline_ends_the_wait_there() -> None:
    link = FakeLink([(0.0015, "answer")])
    accepted: list[str] = []
    assert not wait(link, accepted, until=0.001, poll_until=0.0004)
    assert accepted == [] and link.now == 0.001


def test_a_stop_ends_the_wait_after_the_waiting_take() -> None:
    link = FakeLink([])
    accepted: list[str] = []
    assert not wait(link, accepted, until=10.0, poll_until=0.0, stopped=True)
    assert len(link.timeouts) == 1 and link.now == 0.1


def test_a_flood_of_messages_that_do_not_answer_ends_the_wait_at_the_deadline() -> None:
    """More queued than the cycle can take (10 000 at 1 µs a take): the wait ends at its
    deadline with the rest still queued, not when the flood does."""
    link = FakeLink([(0.0, "rejected")] * 10_000)
    accepted: list[str] = []
    assert not wait(link, accepted, until=0.001, poll_until=0.0004)
    assert 0.001 <= link.now < 0.00101 and len(link.arrivals) > 8000
