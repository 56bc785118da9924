"""Checkpoints reload without training code and serve identical blocks."""

import json

import numpy as np
import pytest

from tacforcing.server.model import (
    NormStats,
    TacForcingPolicy,
    fake_observation,
    load_checkpoint,
    model_id,
    random_policy,
    save_checkpoint,
    tiny_config,
)


def test_round_trip_same_blocks(tmp_path):
    cfg = tiny_config(window=2)
    policy = random_policy(cfg, seed=1)
    norm = NormStats.fit(
        np.random.default_rng(0).normal(3, 2, (100, cfg.action_dim)),
        np.random.default_rng(1).normal(size=(100, cfg.proprio_dim)),
    )
    policy.norm = norm
    save_checkpoint(tmp_path, policy.model, norm, meta={"command": "test"})
    model, norm2, meta = load_checkpoint(tmp_path)
    assert model.config == cfg and meta == {"command": "test"}
    again = TacForcingPolicy(model, norm2, model_id=model_id(tmp_path))
    obs, touch = fake_observation(cfg, np.random.default_rng(0))
    np.testing.assert_array_equal(policy.start(obs, touch, 5)[1], again.start(obs, touch, 5)[1])
    assert len(again.model_id) == 12


def test_missing_file_and_unknown_key_are_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a TacForcing checkpoint"):
        load_checkpoint(tmp_path)
    policy = random_policy(tiny_config())
    save_checkpoint(tmp_path, policy.model, policy.norm)
    data = json.loads((tmp_path / "config.json").read_text())
    data["bogus"] = 1
    (tmp_path / "config.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="bogus"):
        load_checkpoint(tmp_path)


def test_actions_are_clipped_to_the_demonstrated_range():
    norm = NormStats.fit(np.array([[0.0, -1.0], [1.0, 1.0]]), np.zeros((2, 1)))
    out = norm.unnormalize_actions(np.array([[100.0, -100.0], [0.0, 0.0]], np.float32))
    assert out[0].tolist() == [1.0, -1.0]
    assert NormStats.from_dict(norm.to_dict()).action_max.tolist() == [1.0, 1.0]
    legacy = {k: v for k, v in norm.to_dict().items() if k not in ("action_min", "action_max")}
    assert NormStats.from_dict(legacy).action_min is None  # old checkpoints: no clipping
