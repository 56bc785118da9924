"""Concurrent sessions through the micro-batcher give the blocks of serving each session alone."""

from __future__ import annotations

import threading
import time

import numpy as np

from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.sessions import SessionStore
from tests.serving.conftest import connect
from tests.serving.helpers import GatedPolicy, episode_inputs, wait_until

SESSIONS = 6


def _serial(policy, obs, frames, seed):
    state, block = policy.start(obs, frames[0], seed)
    blocks = [block]
    for frame in frames[1:]:
        state, block = policy.step(state, frame)
        blocks.append(block)
    return np.stack(blocks)


def _session(core, obs, frames, seed, out, index, barrier):
    barrier.wait()
    reply = core.handle(StartChunk("", 1, obs["images"], obs["proprio"], obs["instruction"], frames[0], seed))
    replies = [reply]
    for k, frame in enumerate(frames[1:], start=2):
        barrier.wait()  # push together, so the batcher has company
        replies.append(core.handle(PushTactile(reply.session_id, k, 1, frame)))
    out[index] = replies


def _run_batched(policy, first_seed: int) -> tuple[list, list]:
    """SESSIONS sessions streamed side by side through one core (pushes released together, so the
    batcher has company); returns their inputs and replies. A long wait makes batching certain on a
    loaded machine; the results must not depend on it."""
    core = new_core(policy, SessionStore(max_sessions=SESSIONS), max_batch=SESSIONS, max_wait_s=0.2)
    inputs = [episode_inputs(policy.config, seed=first_seed + i) for i in range(SESSIONS)]
    out: list = [None] * SESSIONS
    barrier = threading.Barrier(SESSIONS)
    threads = [
        threading.Thread(target=_session, args=(core, *inputs[i], i, out, i, barrier))
        for i in range(SESSIONS)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    core.batcher.stop()
    assert max(r.timing.batch_size for replies in out for r in replies) > 1
    return inputs, out


def test_batched_equals_serial(policy):
    inputs, out = _run_batched(policy, 100)
    for i, replies in enumerate(out):
        assert [r.block_index for r in replies] == list(range(1, policy.config.num_blocks + 1))
        streamed = np.stack([r.actions for r in replies])
        np.testing.assert_allclose(streamed, _serial(policy, *inputs[i], i), atol=1e-5, rtol=1e-5)


def _push_thread(core, results, key, session_id, sequence, frame):
    def run():
        results[key] = core.handle(PushTactile(session_id, sequence, 1, frame))

    thread = threading.Thread(target=run)
    thread.start()
    return thread


def test_sessions_at_different_blocks_share_a_batch(policy):
    # Session c holds a model call running (gated); a and b, at different blocks, arrive meanwhile
    # and must run together in the next call.
    gated = GatedPolicy(policy)
    core = new_core(gated, SessionStore(max_sessions=3), max_batch=3, max_wait_s=0.0)
    a_obs, a_frames = episode_inputs(policy.config, 1)
    b_obs, b_frames = episode_inputs(policy.config, 2)
    c_obs, c_frames = episode_inputs(policy.config, 3)
    a = core.handle(StartChunk("", 1, a_obs["images"], a_obs["proprio"], "", a_frames[0], 1))
    core.handle(PushTactile(a.session_id, 2, 1, a_frames[1]))  # a is now one block ahead
    b = core.handle(StartChunk("", 1, b_obs["images"], b_obs["proprio"], "", b_frames[0], 2))
    c = core.handle(StartChunk("", 1, c_obs["images"], c_obs["proprio"], "", c_frames[0], 3))
    gated.gate.clear()
    gated.entered.clear()
    results: dict = {}
    threads = [_push_thread(core, results, "c", c.session_id, 2, c_frames[1])]
    assert gated.entered.wait(60)
    threads += [
        _push_thread(core, results, "a", a.session_id, 3, a_frames[2]),
        _push_thread(core, results, "b", b.session_id, 2, b_frames[1]),
    ]
    wait_until(lambda: core.batcher.pending() == 2)
    gated.gate.set()
    for t in threads:
        t.join(60)
    core.batcher.stop()
    assert results["a"].block_index == 3 and results["b"].block_index == 2
    assert results["a"].timing.batch_size == results["b"].timing.batch_size == 2
    assert results["c"].timing.batch_size == 1
    a_obs["instruction"] = b_obs["instruction"] = ""
    np.testing.assert_allclose(results["a"].actions, _serial(policy, a_obs, a_frames, 1)[2], atol=1e-5)
    np.testing.assert_allclose(results["b"].actions, _serial(policy, b_obs, b_frames, 2)[1], atol=1e-5)


def _open(core, config, n: int) -> list:
    out = []
    for i in range(n):
        obs, frames = episode_inputs(config, 10 + i)
        out.append(core.handle(StartChunk("", 1, obs["images"], obs["proprio"], "", frames[0], i)))
    return out


def test_lone_push_with_idle_sessions_runs_at_once_on_its_own_thread(policy):
    # A long window: the old batcher waited it out whenever another session was open.
    gated = GatedPolicy(policy)
    core = new_core(gated, SessionStore(max_sessions=8), max_batch=8, max_wait_s=30.0)
    sessions = _open(core, policy.config, 5)  # one pushes, four stay idle
    _, frames = episode_inputs(policy.config, 10)
    before = core.batcher.stats.calls
    reply = core.handle(PushTactile(sessions[0].session_id, 2, 1, frames[1]))
    stats = core.batcher.stats
    core.batcher.stop()
    assert reply.block_index == 2 and reply.timing.batch_size == 1
    assert stats.lingers == 0 and stats.handoffs == 0 and stats.calls == before + 1
    assert gated.threads == [threading.get_ident()]  # the model ran on the request's own thread


def test_leader_waits_only_for_requests_already_received(policy):
    core = new_core(policy, SessionStore(max_sessions=4), max_batch=4, max_wait_s=0.05)
    sessions = _open(core, policy.config, 2)
    _, frames = episode_inputs(policy.config, 10)
    with core.batcher.arriving():  # another request is being decoded right now
        reply = core.handle(PushTactile(sessions[0].session_id, 2, 1, frames[1]))
    assert core.batcher.stats.lingers == 1 and reply.timing.batch_size == 1
    core.handle(PushTactile(sessions[1].session_id, 2, 1, frames[1]))
    core.batcher.stop()
    assert core.batcher.stats.lingers == 1


def test_batched_blocks_are_bit_identical_to_serving_alone(policy):
    # Defect 2 of the audit: with batching on, blocks differed by a few ulp from the session alone.
    policy.model.batch_invariant = True  # what ServingApp sets (AppOptions.batch_invariant)
    inputs, out = _run_batched(policy, 200)
    for i, replies in enumerate(out):
        np.testing.assert_array_equal(np.stack([r.actions for r in replies]), _serial(policy, *inputs[i], i))


def test_one_threads_requests_share_a_call_and_a_sessions_retry_follows_its_original(policy):
    # handle_many is the ZeroMQ listener's path: everything it read at once, served from one thread.
    core = new_core(policy, SessionStore(max_sessions=4), max_batch=4, max_wait_s=0.0)
    a, b = _open(core, policy.config, 2)
    _, frames = episode_inputs(policy.config, 10)
    push_a = PushTactile(a.session_id, 2, 1, frames[1])
    calls = [
        (push_a, CallContext()),
        (PushTactile(b.session_id, 2, 1, frames[1]), CallContext()),
        (push_a, CallContext()),  # a's retry in the same read: served after the original
        (PushTactile("f" * 32, 2, 1, frames[1]), CallContext()),  # unknown session
    ]
    out = core.handle_many(calls)
    core.batcher.stop()
    assert out[0].timing.batch_size == out[1].timing.batch_size == 2
    assert not out[0].replayed and out[2].replayed
    np.testing.assert_array_equal(out[2].actions, out[0].actions)
    assert isinstance(out[3], PolicyError) and out[3].code == "NOT_FOUND"
    alone = new_core(policy, SessionStore(max_sessions=1), max_batch=1, max_wait_s=0.0)
    obs, frames_b = episode_inputs(policy.config, 11)
    start = alone.handle(StartChunk("", 1, obs["images"], obs["proprio"], "", frames_b[0], 1))
    serial = alone.handle(PushTactile(start.session_id, 2, 1, frames[1]))
    np.testing.assert_allclose(out[1].actions, serial.actions, atol=1e-5)


def test_a_chunk_start_and_a_push_read_together_share_one_model_call(policy):
    # A start's first block takes the push's S sampling steps: both ride one expert pass, and each
    # session gets exactly what serving it alone gives (the model is batch-invariant by default).
    policy.model.batch_invariant = True
    core = new_core(policy, SessionStore(max_sessions=4), max_batch=4, max_wait_s=0.0)
    (a,) = _open(core, policy.config, 1)
    obs, frames = episode_inputs(policy.config, 12)
    _, frames_a = episode_inputs(policy.config, 10)
    calls = [
        (StartChunk("", 1, obs["images"], obs["proprio"], "", frames[0], 7), CallContext()),
        (PushTactile(a.session_id, 2, 1, frames_a[1]), CallContext()),
    ]
    calls_before, sent = core.batcher.stats.calls, []
    out = core.handle_many(calls, on_reply=lambda i, reply: sent.append(i))
    core.batcher.stop()
    assert core.batcher.stats.calls == calls_before + 1
    assert out[0].timing.batch_size == out[1].timing.batch_size == 2 and sorted(sent) == [0, 1]
    alone = new_core(policy, SessionStore(max_sessions=2), max_batch=1, max_wait_s=0.0)
    start = alone.handle(calls[0][0])
    np.testing.assert_array_equal(out[0].actions, start.actions)
    (b,) = _open(alone, policy.config, 1)  # the same first chunk as session a (same inputs, seed 0)
    np.testing.assert_array_equal(
        out[1].actions, alone.handle(PushTactile(b.session_id, 2, 1, frames_a[1])).actions
    )


def test_a_failed_request_leaves_its_session_unlocked_and_unchanged(policy):
    core = new_core(policy, SessionStore(max_sessions=2), max_batch=2, max_wait_s=0.0)
    (a,) = _open(core, policy.config, 1)
    _, frames = episode_inputs(policy.config, 10)
    wrong_chunk = core.handle_many([(PushTactile(a.session_id, 2, 7, frames[1]), CallContext())])[0]
    assert isinstance(wrong_chunk, PolicyError) and wrong_chunk.code == "FAILED_PRECONDITION"
    session = core.store.get(a.session_id)
    assert not session.lock.locked() and session.last_sequence == 1
    assert core.handle(PushTactile(a.session_id, 2, 1, frames[1])).block_index == 2


def test_zmq_requests_read_during_a_model_call_share_the_next_one(make_app, policy):
    # The listener's thread runs the model itself; what arrives meanwhile waits in libzmq and is
    # read together when the call ends: one call for both sessions, on that same thread.
    app = make_app()
    gated = GatedPolicy(policy)
    app.core.batcher.policy = gated
    wires = [connect(app, "zmq") for _ in range(3)]
    sessions = []
    for i, wire in enumerate(wires):
        obs, frames = episode_inputs(policy.config, 20 + i)
        sessions.append((wire, wire.start(obs, frames[0], 1, seed=i).session_id, frames))
    gated.gate.clear()
    results: dict = {}

    def push(i: int) -> None:
        wire, sid, frames = sessions[i]
        results[i] = wire.push(sid, 2, 1, frames[1])

    threads = [threading.Thread(target=push, args=(0,))]
    threads[0].start()
    assert gated.entered.wait(60)  # the first session's call holds the listener's thread
    threads += [threading.Thread(target=push, args=(i,)) for i in (1, 2)]
    for t in threads[1:]:
        t.start()
    time.sleep(0.5)  # both requests are now waiting in the socket (a bound, not a measurement)
    gated.gate.set()
    for t in threads:
        t.join(60)
    assert results[0].timing.batch_size == 1
    assert results[1].timing.batch_size == results[2].timing.batch_size == 2
    assert len(set(gated.threads)) == 1  # every model call ran on the listener's one thread


def test_stop_waits_for_the_running_call_and_returns_when_it_ends(policy):
    # stop() is woken by the end of the call it waits for, not by its own timeout; the request
    # that was running gets its block, one after stop() gets UNAVAILABLE.
    gated = GatedPolicy(policy)
    core = new_core(gated, SessionStore(max_sessions=2), max_batch=2, max_wait_s=0.0)
    obs, frames = episode_inputs(policy.config, 1)
    a = core.handle(StartChunk("", 1, obs["images"], obs["proprio"], "", frames[0], 1))
    gated.gate.clear()
    gated.entered.clear()
    results: dict = {}
    pusher = _push_thread(core, results, "a", a.session_id, 2, frames[1])
    assert gated.entered.wait(60)
    stopped = threading.Event()
    stopper = threading.Thread(target=lambda: (core.batcher.stop(timeout_s=60), stopped.set()))
    stopper.start()
    wait_until(lambda: core.batcher._stopped)
    assert not stopped.wait(0.2)  # the call still runs: stop() waits for it
    gated.gate.set()
    assert stopped.wait(30), "stop() was not woken when the call ended"
    pusher.join(60)
    stopper.join(60)
    assert results["a"].block_index == 2
    try:
        core.handle(PushTactile(a.session_id, 3, 1, frames[2]))
    except PolicyError as exc:
        assert exc.code.name == "UNAVAILABLE"
    else:
        raise AssertionError("a request after stop() was served")
