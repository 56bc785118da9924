"""The tick wait: never early, ends early only for a finished reply, and no later than the OS sleep."""

import time

from tacforcing.client.clock import SPIN_S, sleep_until


def test_returns_at_the_deadline_never_before():
    for wait in (0.0, SPIN_S / 2, 0.02):
        deadline = time.monotonic() + wait
        assert sleep_until(deadline) is False
        assert time.monotonic() >= deadline


def test_a_past_deadline_returns_at_once():
    t0 = time.monotonic()
    sleep_until(t0 - 1.0)
    assert time.monotonic() - t0 < 0.01


def test_done_in_the_last_stretch_ends_the_wait_and_says_so():
    deadline = time.monotonic() + 0.05
    assert sleep_until(deadline, lambda: time.monotonic() >= deadline - SPIN_S / 2) is True
    assert sleep_until(time.monotonic() + 0.01, lambda: False) is False
