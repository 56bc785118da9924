"""Every checkpoint training saves carries a model card; ``TacForcingPolicy.from_pretrained`` loads one
in one call."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tacforcing.server.model import (
    TacForcingPolicy,
    fake_observation,
    model_id,
    random_policy,
    save_checkpoint,
    tiny_config,
)
from tacforcing.server.model.checkpoint import CheckpointNotFound
from tacforcing.server.training.model_card import add_eval_record, train_command, write_model_card

OPTIONS = {"data": "data/demos", "out": "runs/x", "mode": "base", "steps": 3000, "seed": 2}


@pytest.fixture
def checkpoint(tmp_path):
    policy = random_policy(tiny_config(), seed=3)
    meta = {"train_options": OPTIONS, "step": 3000, "data": {"episodes": 7, "tasks": {"lift_can": 7}}}
    folder = save_checkpoint(tmp_path / "run" / "checkpoint", policy.model, policy.norm, meta=meta)
    return write_model_card(folder).parent, policy


def test_the_card_says_data_command_and_limits(checkpoint):
    folder, _ = checkpoint
    card = (folder / "README.md").read_text()
    assert f"`{model_id(folder)}`" in card
    assert "tacforcing train --data data/demos --out runs/x --mode base --seed 2" in card
    assert "lift_can 7" in card and "Optimiser steps: 3000" in card
    assert "up to 16 UTF-8 bytes" in card  # tiny_config's instruction limit
    assert f"tacforcing eval --checkpoint {folder} --task all --episodes 100 --card" in card


def test_an_evaluation_adds_success_per_task_with_intervals(checkpoint):
    folder, _ = checkpoint
    summary = {
        "lift_can": {
            "episodes": 20,
            "successes": 15,
            "success_rate": 0.75,
            "ci95": [0.531, 0.888],
            "failures": {"crushed": 5},
        }
    }
    plan = {"tasks": ["lift_can"], "episodes": 20, "seed0": 100000, "transport": "inproc"}
    record = {"model_id": model_id(folder), "plan": plan, "summary": summary, "episodes": [{}] * 20}
    add_eval_record(folder, record)
    card = (folder / "README.md").read_text()
    assert "| lift_can | 75 % (15/20) | 53–89 % | crushed 5 |" in card
    assert "--episodes 20 --seed0 100000 --transport inproc" in card
    assert "episodes" not in json.loads((folder / "eval.json").read_text())[0]  # the summary only
    with pytest.raises(ValueError, match="evaluation of model"):
        add_eval_record(folder, {**record, "model_id": "someoneelse"})


def test_from_pretrained_serves_the_saved_blocks(checkpoint):
    folder, policy = checkpoint
    loaded = TacForcingPolicy.from_pretrained(folder)
    obs, touch = fake_observation(policy.config, np.random.default_rng(0))
    np.testing.assert_array_equal(policy.start(obs, touch, 5)[1], loaded.start(obs, touch, 5)[1])
    assert loaded.model_id == model_id(folder)
    assert TacForcingPolicy.from_pretrained(folder, steps_per_block=3).config.steps_per_block == 3


def test_a_run_folder_gets_a_hint(checkpoint):
    folder, _ = checkpoint
    with pytest.raises(CheckpointNotFound, match=f"training run folder, not a checkpoint: pass {folder}"):
        TacForcingPolicy.from_pretrained(folder.parent)


def test_shipped_checkpoints_carry_cards():
    from tacforcing.server.assets import demo_checkpoint

    card = (demo_checkpoint() / "README.md").read_text()
    assert f"`{model_id(demo_checkpoint())}`" in card and "95 % interval" in card


def test_train_command_spells_booleans_and_skips_defaults():
    line = train_command({"data": "d", "out": "o", "strict_isolation": True, "window": None, "lr": 1e-3})
    assert line == "tacforcing train --data d --out o --strict-isolation"
