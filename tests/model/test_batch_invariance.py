"""A session's blocks do not depend on its batch: bit-identical alone or beside any other sessions
(the server's batch-invariant inference, tacforcing.server.model.invariant)."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.server.model import ModelConfig, fake_observation, random_policy, tiny_config
from tacforcing.server.model.config import MODES

BATCHES = (2, 3, 5, 8)


def _inputs(config, n: int):
    rng = np.random.default_rng(7)
    pairs = [fake_observation(config, rng) for _ in range(n)]
    return [o for o, _ in pairs], [t for _, t in pairs]


def _worst_gap(policy, n: int) -> float:
    obs, touch = _inputs(policy.config, n)
    seeds = list(range(100, 100 + n))
    alone = [policy.start_batch([obs[i]], [touch[i]], [seeds[i]]) for i in range(n)]
    worst = 0.0
    for b in BATCHES:
        states, blocks = policy.start_batch(obs[:b], touch[:b], seeds[:b])
        worst = max(worst, *(np.abs(alone[i][1][0] - blocks[i]).max() for i in range(b)))
        # one push of sessions that are at different blocks of their chunks
        mixed = [alone[i][0][0] if i % 2 else states[i] for i in range(b)]
        singles = [policy.step_batch([s], [touch[i]])[1][0] for i, s in enumerate(mixed)]
        _, together = policy.step_batch(mixed, touch[:b])
        worst = max(worst, *(np.abs(singles[i] - together[i]).max() for i in range(b)))
    return float(worst)


@pytest.mark.parametrize("config", [tiny_config(), ModelConfig()], ids=["tiny", "default"])
def test_blocks_are_bit_identical_alone_and_in_any_batch(config):
    policy = random_policy(config, seed=3)
    policy.model.batch_invariant = True
    assert _worst_gap(policy, max(BATCHES)) == 0.0


def test_the_plain_batched_path_is_what_differed():
    # Defect 2 of the audit: today's batched step moves a session's numbers by a few ulp. If this
    # ever holds exactly, the invariant path is no longer needed on this platform (and costs time).
    policy = random_policy(ModelConfig(), seed=3)
    assert _worst_gap(policy, max(BATCHES)) > 0.0


STREAMING = [m for m, (synchronous, _, _) in MODES.items() if not synchronous]


@pytest.mark.parametrize("mode", STREAMING)
@pytest.mark.parametrize(
    "extra",
    [{}, {"continuity_actions": 2}, {"relative_actions": True, "last_action_input": True}],
    ids=["plain", "continuity", "relative"],
)
def test_starts_and_pushes_in_one_pass_equal_them_apart(mode, extra):
    """What the batcher runs when chunk starts and pushes wait together: one expert pass over both
    gives every session exactly its own start or push."""
    config = tiny_config(mode=mode, **extra)
    policy = random_policy(config, seed=5)
    policy.model.batch_invariant = True
    obs, touch = _inputs(config, 5)
    for o in obs:
        o["last_action"] = np.full(config.action_dim, 0.1, np.float32)
    running, _ = policy.start_batch(obs[:3], touch[:3], [1, 2, 3])
    running[1] = policy.step(running[1], touch[1])[0]  # pushes at different blocks
    started, first, stepped, nxt = policy.start_step_batch(obs[3:], touch[3:], [4, 5], running, touch[:3])
    for i in range(2):
        state, block = policy.start(obs[3 + i], touch[3 + i], 4 + i)
        np.testing.assert_array_equal(first[i], block)
        np.testing.assert_array_equal(policy.step(started[i], touch[0])[1], policy.step(state, touch[0])[1])
    for i in range(3):
        state, block = policy.step(running[i], touch[i])
        np.testing.assert_array_equal(nxt[i], block)
        np.testing.assert_array_equal(policy.step(stepped[i], touch[i])[1], policy.step(state, touch[i])[1])


@pytest.mark.parametrize("config", [tiny_config(), ModelConfig()], ids=["tiny", "default"])
def test_a_lone_session_on_one_thread_equals_it_in_a_batch_on_two(config):
    # The server runs small calls on one torch thread and large ones on all (serving/threads.py):
    # a session's numbers must not depend on which it got.
    import torch

    policy = random_policy(config, seed=3)
    policy.model.batch_invariant = True
    obs, touch = _inputs(config, 8)
    seeds = list(range(100, 108))
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        alone = [policy.start_batch([obs[i]], [touch[i]], [seeds[i]]) for i in range(8)]
        pushed = [policy.step_batch(alone[i][0], [touch[i]])[1][0] for i in range(8)]
        torch.set_num_threads(2)
        states, blocks = policy.start_batch(obs, touch, seeds)
        _, together = policy.step_batch(states, touch)
    finally:
        torch.set_num_threads(before)
    for i in range(8):
        np.testing.assert_array_equal(alone[i][1][0], blocks[i])
        np.testing.assert_array_equal(pushed[i], together[i])
