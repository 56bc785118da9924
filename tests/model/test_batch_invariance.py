"""A session's blocks do not depend on its batch: bit-identical alone or beside any other sessions
(the server's batch-invariant inference, tacforcing.server.model.invariant)."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.server.model import ModelConfig, fake_observation, random_policy, tiny_config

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
