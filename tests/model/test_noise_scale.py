"""The sampling temperature: the chunk's initial noise is scaled, 1 is what was trained, and a
checkpoint written before the setting existed samples as it always did."""

import json

import numpy as np
import pytest

from tacforcing.server.model import (
    fake_observation,
    load_checkpoint,
    random_policy,
    save_checkpoint,
    tiny_config,
)


def test_initial_noise_is_scaled_and_zero_is_seed_free():
    policy = random_policy(tiny_config(), seed=0)
    half = random_policy(tiny_config(noise_scale=0.5), seed=0)
    np.testing.assert_allclose(half.initial_noise([7]).numpy(), 0.5 * policy.initial_noise([7]).numpy())
    cold = random_policy(tiny_config(noise_scale=0.0), seed=0)
    obs, touch = fake_observation(cold.config, np.random.default_rng(0))
    np.testing.assert_array_equal(cold.start(obs, touch, 1)[1], cold.start(obs, touch, 2)[1])
    assert not np.array_equal(policy.start(obs, touch, 1)[1], policy.start(obs, touch, 2)[1])


def test_old_config_without_the_field_loads_at_scale_one(tmp_path):
    policy = random_policy(tiny_config(), seed=0)
    save_checkpoint(tmp_path, policy.model, policy.norm, meta={})
    config = json.loads((tmp_path / "config.json").read_text())
    del config["noise_scale"]
    (tmp_path / "config.json").write_text(json.dumps(config))
    model, _, _ = load_checkpoint(tmp_path)
    assert model.config.noise_scale == 1.0
    assert load_checkpoint(tmp_path, noise_scale=0.3)[0].config.noise_scale == 0.3


def test_negative_scale_is_refused():
    with pytest.raises(ValueError, match="noise_scale"):
        tiny_config(noise_scale=-1.0)
