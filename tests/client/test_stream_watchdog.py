"""The Stream call's watchdog: it cancels the call once the request in flight passes its deadline,
and never for a request that was answered (disarmed) in time."""

from __future__ import annotations

import threading
import time

from tacforcing.client.grpc_stream import _Watchdog

HANG_S = 10.0  # a guard against a hang, not a timing bound


class _Call:
    def __init__(self) -> None:
        self.cancelled = threading.Event()

    def cancel(self) -> None:
        self.cancelled.set()


def _watchdog() -> tuple[_Watchdog, _Call]:
    call = _Call()
    return _Watchdog(call), call


def test_a_request_past_its_deadline_cancels_the_call():
    dog, call = _watchdog()
    dog.arm(time.monotonic() + 0.02)
    assert call.cancelled.wait(HANG_S) and dog.fired
    dog.close()


def test_an_answered_request_is_never_cancelled():
    dog, call = _watchdog()
    for _ in range(1000):
        dog.arm(time.monotonic() + 0.5)  # far enough that a busy machine still disarms in time
        dog.disarm()
    time.sleep(0.7)  # past every deadline armed above
    assert not call.cancelled.is_set() and not dog.fired
    dog.close()


def test_an_earlier_deadline_wakes_a_watchdog_that_sleeps_towards_a_later_one():
    dog, call = _watchdog()
    dog.arm(time.monotonic() + 3600)
    time.sleep(0.05)  # the thread now sleeps towards the far deadline
    dog.disarm()
    dog.arm(time.monotonic() + 0.02)
    assert call.cancelled.wait(HANG_S) and dog.fired
    dog.close()


def test_a_deadline_armed_right_after_a_disarm_is_kept():
    # The thread may be between reading a cleared deadline and going to sleep: no wake-up is lost.
    dog, call = _watchdog()
    for _ in range(200):
        dog.arm(time.monotonic() + 3600)
        dog.disarm()
    dog.arm(time.monotonic() + 0.02)
    assert call.cancelled.wait(HANG_S) and dog.fired
    dog.close()
