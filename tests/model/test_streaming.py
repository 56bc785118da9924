"""Streaming start + K−1 steps equals the offline reference; cached = uncached; batched = serial."""

import numpy as np
import pytest
import torch

from tacforcing.server.model import MODES, StreamState, fake_observation, random_policy, tiny_config

from .helpers import make_inputs, make_model, stream_chunk


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("window", [None, 1, 2])
def test_streaming_equals_offline_reference(mode, window):
    cfg = tiny_config(mode=mode, window=window, expert_layers=2)
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg)
    streamed = stream_chunk(model, ctx, frames, noise)
    reference = model.sample_reference(ctx, frames, noise)
    assert streamed.shape == (2, cfg.horizon, cfg.action_dim)
    torch.testing.assert_close(streamed, reference, rtol=1e-5, atol=1e-5)


def test_touch_changes_later_blocks_only_in_streaming_modes():
    for mode, reacts in (("base", False), ("fixed_tactile", False), ("no_eata", True), ("tacforcing", True)):
        cfg = tiny_config(mode=mode)
        model = make_model(cfg)
        ctx, frames, noise = make_inputs(cfg)
        altered = frames.clone()
        altered[:, 2:] *= 7
        a, b = stream_chunk(model, ctx, frames, noise), stream_chunk(model, ctx, altered, noise)
        first_two = slice(0, 2 * cfg.block_size)
        assert torch.equal(a[:, first_two], b[:, first_two])
        assert (not torch.allclose(a, b)) == reacts, mode


def test_finished_chunk_refuses_another_step():
    cfg = tiny_config()
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg)
    state, _ = model.start(ctx, frames[:, 0], noise)
    for k in range(1, cfg.num_blocks):
        state, _ = model.step(state, frames[:, k])
    with pytest.raises(ValueError, match="finished"):
        model.step(state, frames[:, 0])


def test_policy_replays_bit_for_bit_and_batched_equals_serial():
    cfg = tiny_config(expert_layers=2)
    policy = random_policy(cfg, seed=3)
    rng = np.random.default_rng(0)
    sessions = [fake_observation(cfg, rng) for _ in range(3)]

    def serial(obs, touch, seed):
        state, block = policy.start(obs, touch, seed)
        out = [block]
        for k in range(cfg.num_blocks - 1):
            state, block = policy.step(state, touch * (k + 2))
            out.append(block)
        return np.concatenate(out)

    first = [serial(o, t, i) for i, (o, t) in enumerate(sessions)]
    again = [serial(o, t, i) for i, (o, t) in enumerate(sessions)]
    for a, b in zip(first, again, strict=False):
        np.testing.assert_array_equal(a, b)

    # three sessions, started together, then stepped at different positions of their chunks
    states, blocks = policy.start_batch([o for o, _ in sessions], [t for _, t in sessions], [0, 1, 2])
    outs = [[blocks[i]] for i in range(3)]
    states[1], b1 = policy.step(states[1], sessions[1][1] * 2)  # the second session runs one block ahead
    outs[1].append(b1)
    for _k in range(cfg.num_blocks - 1):
        live = [i for i in range(3) if len(outs[i]) < cfg.num_blocks]
        new, blocks = policy.step_batch(
            [states[i] for i in live], [sessions[i][1] * (len(outs[i]) + 1) for i in live]
        )
        for j, i in enumerate(live):
            states[i] = new[j]
            outs[i].append(blocks[j])
    for i in range(3):
        np.testing.assert_allclose(np.concatenate(outs[i]), first[i], rtol=1e-5, atol=1e-5)


def test_state_stack_split_round_trip_and_nbytes():
    cfg = tiny_config()
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg, batch=3)
    state, _ = model.start(ctx, frames[:, 0], noise)
    parts = state.split()
    assert [p.batch_size for p in parts] == [1, 1, 1]
    again = StreamState.stack(parts)
    assert torch.equal(again.actions, state.actions)
    assert sum(p.nbytes() for p in parts) == state.nbytes()
