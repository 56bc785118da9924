"""The tick wait: never early, ends early only for a reply that is done before the deadline (one that
comes later is late, whatever it is), on a fake clock so that a loaded machine cannot decide it."""

import time

import pytest

from tacforcing.client import clock
from tacforcing.client.clock import SPIN_S, sleep_until


class FakeClock:
    """monotonic() and sleep() of a clock that moves only when slept on or yielded (10 µs a yield)."""

    def __init__(self) -> None:
        self.now, self.slept = 100.0, []

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now += seconds

    def sched_yield(self) -> None:
        self.now += 1e-5


@pytest.fixture
def fake(monkeypatch):
    f = FakeClock()
    monkeypatch.setattr(clock.time, "monotonic", f.monotonic)
    monkeypatch.setattr(clock.time, "sleep", f.sleep)
    monkeypatch.setattr(clock.os, "sched_yield", f.sched_yield)
    return f


def test_sleeps_to_just_before_the_deadline_then_yields_up_to_it(fake):
    deadline = fake.now + 0.02
    assert sleep_until(deadline) is False
    assert fake.slept == [pytest.approx(0.02 - SPIN_S)]
    assert deadline <= fake.now < deadline + 2e-5


def test_a_short_or_past_deadline_is_not_slept_on(fake):
    sleep_until(fake.now + SPIN_S / 2)
    sleep_until(fake.now - 1.0)
    assert fake.slept == []


def test_done_before_the_deadline_ends_the_wait_and_says_so(fake):
    deadline = fake.now + 0.02
    assert sleep_until(deadline, lambda: fake.now >= deadline - SPIN_S / 2) is True
    assert fake.now < deadline


def test_done_only_after_the_deadline_is_late(fake):
    deadline = fake.now + 0.02
    assert sleep_until(deadline, lambda: fake.now > deadline + 1.0) is False


def test_on_the_real_clock_it_is_never_early():
    for wait in (0.0, SPIN_S / 2, 0.02):
        deadline = time.monotonic() + wait
        sleep_until(deadline)
        assert time.monotonic() >= deadline
