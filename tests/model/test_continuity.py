"""Chunk-start continuity: a chunk's first actions are pulled toward the last commanded action (the
first one lands on it), the rest of the chunk is free, nothing changes without a last action, and
streaming still equals the offline reference."""

import numpy as np
import pytest
import torch

from tacforcing.server.evaluation.inproc import InProcessTransport
from tacforcing.server.model import MODES, fake_observation, random_policy, tiny_config
from tacforcing.server.model.continuity import make_anchor, prefix_weights
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.sessions import SessionStore

from .helpers import make_inputs, make_model


def _policy(continuity: int, mode: str = "tacforcing"):
    return random_policy(tiny_config(mode=mode, continuity_actions=continuity), seed=1)


def test_prefix_weights_fall_linearly_from_one():
    np.testing.assert_allclose(
        prefix_weights(tiny_config(continuity_actions=4)).numpy(), [1, 0.75, 0.5, 0.25]
    )


@pytest.mark.parametrize("mode", sorted(MODES))
def test_first_action_lands_on_the_last_action_and_later_ones_are_free(mode):
    on, off = _policy(2, mode), _policy(0, mode)  # C = B = 2: weights 1, 0.5
    obs, touch = fake_observation(on.config, np.random.default_rng(0))
    last = np.linspace(-0.5, 0.5, on.config.action_dim).astype(np.float32)
    state, block = on.start({**obs, "last_action": last}, touch, seed=5)
    free_state, free = off.start(obs, touch, seed=5)
    np.testing.assert_allclose(block[0], last, atol=1e-5)
    # the pull falls with the position: the prefix is nearer the last action than the free chunk is
    assert np.abs(block[1] - last).max() < np.abs(free[1] - last).max()
    # the next block is not pulled, but denoised around the prefix: not the free chunk's either
    assert not np.allclose(on.step(state, touch)[1], off.step(free_state, touch)[1])


def test_without_a_last_action_nothing_changes_bit_for_bit():
    on, off = _policy(5), _policy(0)
    obs, touch = fake_observation(on.config, np.random.default_rng(2))
    s_on, b_on = on.start(obs, touch, seed=9)
    s_off, b_off = off.start(obs, touch, seed=9)
    np.testing.assert_array_equal(b_on, b_off)
    for _ in range(on.config.num_blocks - 1):
        (s_on, b_on), (s_off, b_off) = on.step(s_on, touch), off.step(s_off, touch)
        np.testing.assert_array_equal(b_on, b_off)


@pytest.mark.parametrize("mode", sorted(MODES))
def test_streaming_with_continuity_equals_the_offline_reference(mode):
    cfg = tiny_config(mode=mode, expert_layers=2, continuity_actions=7)  # past block 1 (B = 4)
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg)
    anchor = make_anchor(cfg, noise, torch.randn(2, cfg.action_dim), torch.tensor([True, False]))
    state, block = model.start(ctx, frames[:, 0], noise, anchor)
    blocks = [block]
    for k in range(2, cfg.num_blocks + 1):
        state, block = model.step(state, frames[:, k - 1])
        blocks.append(block)
    reference = model.sample_reference(ctx, frames, noise, anchor)
    torch.testing.assert_close(torch.cat(blocks, dim=1), reference, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(reference[0, 0], anchor.target[0], rtol=1e-5, atol=1e-5)


def test_batched_sessions_with_and_without_a_last_action_equal_each_alone():
    policy = _policy(5)
    policy.model.batch_invariant = True
    rng = np.random.default_rng(3)
    pairs = [fake_observation(policy.config, rng) for _ in range(3)]
    obs = [
        pairs[0][0],
        {**pairs[1][0], "last_action": np.full(policy.config.action_dim, 0.2, np.float32)},
        pairs[2][0],
    ]
    touch = [t for _, t in pairs]
    states, blocks = policy.start_batch(obs, touch, [1, 2, 3])
    _, pushed = policy.step_batch(states, touch)
    for i in range(3):
        alone_state, alone_block = policy.start_batch([obs[i]], [touch[i]], [i + 1])
        np.testing.assert_array_equal(blocks[i], alone_block[0])
        np.testing.assert_array_equal(pushed[i], policy.step_batch(alone_state, [touch[i]])[1][0])


def _reads_last_action(policy) -> bool:
    core = new_core(policy, SessionStore())
    try:
        return InProcessTransport(core).server_info(5.0).reads_last_action
    finally:
        core.batcher.stop()


def test_the_handshake_asks_for_the_last_action_and_bad_lengths_are_refused():
    assert _reads_last_action(_policy(5))
    assert not _reads_last_action(_policy(0))
    with pytest.raises(ValueError, match="continuity_actions"):
        tiny_config(continuity_actions=tiny_config().horizon + 1)
