"""Drain serves live sessions for the whole announced window, over both transports, and refuses
only new sessions; replies keep coming until the listeners stop."""

from __future__ import annotations

import threading
import time

import pytest

from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.transports import TRANSPORTS
from tests.serving.conftest import connect
from tests.serving.helpers import GatedPolicy, episode_inputs


def _drive(wire, obs, frames, sid, sequence, stop, log):
    """Keep a live session busy (pushes, a new chunk after the last block) until ``stop``."""
    block = None
    while not stop.is_set():
        sequence += 1
        try:
            if block is None or block.last_block:
                block = wire.start(obs, frames[0], sequence, session_id=sid, seed=sequence)
            else:
                block = wire.push(sid, sequence, block.chunk_id, frames[block.block_index])
            log.append((time.monotonic(), "ok"))
        except PolicyError as exc:
            log.append((time.monotonic(), exc.code.value))
            return


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_live_sessions_are_served_for_the_whole_window(make_app, policy, transport):
    app = make_app(drain_s=2.0)  # long enough for several requests on a loaded 2-core machine
    stopping: list[float] = []
    for listener in app.listeners.values():  # record when the window ended and stopping began
        real_stop = listener.stop
        listener.stop = lambda grace, real=real_stop: (stopping.append(time.monotonic()), real(grace))[1]
    wire = connect(app, transport)
    obs, frames = episode_inputs(policy.config, 0)
    sid = wire.start(obs, frames[0], 1, seed=1).session_id
    stop, log = threading.Event(), []
    driver = threading.Thread(target=_drive, args=(wire, obs, frames, sid, 1, stop, log))
    drain = threading.Thread(target=app.drain)
    driver.start()
    time.sleep(0.1)
    drain.start()
    time.sleep(0.3)
    with pytest.raises(PolicyError) as err:  # new sessions go elsewhere
        connect(app, transport).start(obs, frames[0], 1, seed=0)
    assert err.value.code == "UNAVAILABLE"
    drain.join(timeout=60)
    stop.set()
    driver.join(timeout=60)
    window_end = min(stopping)
    inside = [code for at, code in log if at < window_end]
    assert len(inside) >= 3 and set(inside) == {"ok"}  # not one refusal before the listeners stop


def test_a_request_during_the_zmq_stop_gets_an_answer_not_silence(make_app, policy):
    # Defect 7 of the audit: a request sent while the ZeroMQ listener finished its in-flight work
    # got no reply at all, and its client waited out its timeout. The listener's thread is inside
    # a model call (gated) when the stop begins; a request sent meanwhile must be answered when
    # the call ends.
    app = make_app(grace_s=10.0)
    gated = GatedPolicy(policy)
    app.core.batcher.policy = gated
    busy, other = connect(app, "zmq"), connect(app, "zmq")
    obs, frames = episode_inputs(policy.config, 0)
    sid = busy.start(obs, frames[0], 1, seed=1).session_id
    gated.gate.clear()
    in_flight = threading.Thread(target=lambda: busy.push(sid, 2, 1, frames[1]), daemon=True)
    in_flight.start()
    assert gated.entered.wait(60)  # the push is in its model call
    listener = app.listeners["zmq"]
    stopper = threading.Thread(target=listener.stop, args=(10.0,))
    stopper.start()
    outcome: list = []

    def ask_other() -> None:
        try:
            other.start(obs, frames[0], 1, seed=2)
            outcome.append("ok")
        except PolicyError as exc:
            outcome.append(exc.code)

    asker = threading.Thread(target=ask_other)
    asker.start()
    time.sleep(0.2)  # its request is now waiting in the socket
    gated.gate.set()
    for thread in (asker, stopper, in_flight):
        thread.join(30)
    assert outcome == ["UNAVAILABLE"]  # an answer, not DEADLINE_EXCEEDED
