"""Concurrent sessions through the micro-batcher give the blocks of serving each session alone."""

from __future__ import annotations

import threading

import numpy as np

from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.sessions import SessionStore
from tests.serving.helpers import episode_inputs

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


def test_batched_equals_serial(policy):
    # A long wait makes batching certain on a loaded machine; the results must not depend on it.
    core = new_core(policy, SessionStore(max_sessions=SESSIONS), max_batch=SESSIONS, max_wait_s=0.2)
    inputs = [episode_inputs(policy.config, seed=100 + i) for i in range(SESSIONS)]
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
    for i, replies in enumerate(out):
        assert [r.block_index for r in replies] == list(range(1, policy.config.num_blocks + 1))
        streamed = np.stack([r.actions for r in replies])
        np.testing.assert_allclose(streamed, _serial(policy, *inputs[i], i), atol=1e-5, rtol=1e-5)


def test_sessions_at_different_blocks_share_a_batch(policy):
    core = new_core(policy, SessionStore(max_sessions=2), max_batch=2, max_wait_s=0.5)
    a_obs, a_frames = episode_inputs(policy.config, 1)
    b_obs, b_frames = episode_inputs(policy.config, 2)
    a = core.handle(StartChunk("", 1, a_obs["images"], a_obs["proprio"], "", a_frames[0], 1))
    core.handle(PushTactile(a.session_id, 2, 1, a_frames[1]))  # a is now one block ahead
    b = core.handle(StartChunk("", 1, b_obs["images"], b_obs["proprio"], "", b_frames[0], 2))
    results = {}
    ta = threading.Thread(
        target=lambda: results.update(a=core.handle(PushTactile(a.session_id, 3, 1, a_frames[2])))
    )
    tb = threading.Thread(
        target=lambda: results.update(b=core.handle(PushTactile(b.session_id, 2, 1, b_frames[1])))
    )
    ta.start(), tb.start()
    ta.join(30), tb.join(30)
    core.batcher.stop()
    assert results["a"].block_index == 3 and results["b"].block_index == 2
    assert results["a"].timing.batch_size == 2
    a_obs["instruction"] = b_obs["instruction"] = ""
    np.testing.assert_allclose(results["a"].actions, _serial(policy, a_obs, a_frames, 1)[2], atol=1e-5)
    np.testing.assert_allclose(results["b"].actions, _serial(policy, b_obs, b_frames, 2)[1], atol=1e-5)
