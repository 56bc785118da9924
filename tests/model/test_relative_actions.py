"""Relative actions: chunks written as z-scored offsets from the last commanded action."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from tacforcing.server.model import fake_observation, random_policy, tiny_config
from tacforcing.server.model.normalization import NormStats


def offsets_by_hand(episodes, horizon):
    rows = []
    for a in episodes:
        for t in range(len(a)):
            before = a[t - 1] if t else np.zeros(a.shape[1])
            for i in range(horizon):
                rows.append(a[min(t + i, len(a) - 1)] - before)
    rows = np.array(rows)
    return rows.mean(0), rows.std(0)


def test_offset_statistics_are_those_of_every_chunk_start():
    rng = np.random.default_rng(0)
    episodes = [rng.normal(size=(n, 3)).cumsum(0) for n in (7, 12)]
    mean, std = NormStats.fit_offsets(episodes, horizon=4)
    want_mean, want_std = offsets_by_hand(episodes, 4)
    np.testing.assert_allclose(mean, want_mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(std, want_std, rtol=1e-5)


def test_a_chunk_round_trips_through_its_offsets():
    rng = np.random.default_rng(1)
    norm = dataclasses.replace(
        NormStats.identity(3, 2),
        offset_mean=np.float32([0.1, -0.2, 0.0]),
        offset_std=np.float32([0.5, 2.0, 0.01]),
    )
    chunk, last = rng.normal(size=(6, 3)).astype(np.float32), rng.normal(size=3).astype(np.float32)
    z = norm.normalize_chunk(chunk, last)
    np.testing.assert_allclose(z[0], (chunk[0] - last - norm.offset_mean) / norm.offset_std, rtol=1e-5)
    np.testing.assert_allclose(norm.unnormalize_chunk(z[None], last[None])[0], chunk, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        norm.normalize_chunk(chunk, None), (chunk - norm.offset_mean) / norm.offset_std, rtol=1e-5
    )
    with pytest.raises(ValueError, match="reference"):
        norm.unnormalize_chunk(z[None], None)


def test_relative_actions_need_the_last_action_input():
    with pytest.raises(ValueError, match="last_action_input"):
        tiny_config(relative_actions=True)


def test_streamed_blocks_are_the_offline_chunk_about_the_last_action():
    cfg = tiny_config(last_action_input=True, relative_actions=True, expert_layers=2)
    policy = random_policy(cfg, seed=4)
    policy.norm = dataclasses.replace(
        policy.norm,
        offset_mean=np.full(cfg.action_dim, 0.3, np.float32),
        offset_std=np.full(cfg.action_dim, 0.2, np.float32),
    )
    rng = np.random.default_rng(2)
    obs, _ = fake_observation(cfg, rng)
    frames = [fake_observation(cfg, rng)[1] for _ in range(cfg.num_blocks)]
    for last in (None, rng.normal(size=cfg.action_dim).astype(np.float32)):
        seen = {**obs, "last_action": last} if last is not None else obs
        state, block = policy.start(seen, frames[0], seed=9)
        blocks = [block]
        for k in range(1, cfg.num_blocks):
            state, block = policy.step(state, frames[k])
            blocks.append(block)
        ctx = policy.context_inputs([seen])
        z = policy.model.sample_reference(
            ctx, torch.from_numpy(np.stack(frames))[None], policy.initial_noise([9])
        )
        want = policy.norm.unnormalize_chunk(z.numpy(), policy.norm.reference(last)[None])[0]
        np.testing.assert_allclose(np.concatenate(blocks), want, rtol=1e-4, atol=1e-5)
