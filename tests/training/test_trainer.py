"""The trainer: runs, validates per block, resumes after an interruption, and DDP ranks stay in sync."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.multiprocessing as mp

from tacforcing.server.model import load_checkpoint
from tacforcing.server.training.optim import lr_at
from tacforcing.server.training.random_demos import write_random_demos
from tacforcing.server.training.trainer import Trainer, TrainOptions

pytest.importorskip("tacforcing.sim.dataset")


def write_demo_dir(root, episodes: int = 3, length: int = 30) -> str:
    return write_random_demos(root, episodes, length)


def options(tmp_path, data, **kw) -> TrainOptions:
    base = dict(
        data=data, out=str(tmp_path / "run"), steps=4, batch_size=4, warmup=2, val_every=2, preset="small"
    )
    return TrainOptions(**{**base, **kw})


def test_lr_schedule_warmup_and_cosine():
    assert lr_at(0, 1.0, 0.1, 10, 100) == pytest.approx(0.1)
    assert lr_at(9, 1.0, 0.1, 10, 100) == pytest.approx(1.0)
    assert lr_at(100, 1.0, 0.1, 10, 100) == pytest.approx(0.1)
    assert lr_at(55, 1.0, 0.1, 10, 100) == pytest.approx(0.55)


def test_train_logs_per_block_validation_and_resumes(tmp_path):
    data = write_demo_dir(tmp_path / "demos")
    Trainer(options(tmp_path, data)).run()
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [2, 4]
    assert len(log[0]["val_per_block"]) == 10 and np.isfinite(log[-1]["val_loss"])
    resumed = Trainer(options(tmp_path, data, steps=6))
    assert resumed.step == 4  # picked up the saved state, not from scratch
    resumed.run()
    model, norm, meta = load_checkpoint(tmp_path / "run" / "checkpoint")
    assert meta["step"] == 6 and model.config.image_size == (16, 16) and model.config.action_dim == 16
    assert norm.action_std.shape == (16,)
    assert "Optimiser steps: 6" in (tmp_path / "run" / "checkpoint" / "README.md").read_text()  # the card


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank: int, world: int, port: int, data: str, out: str) -> None:
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    trainer = Trainer(
        TrainOptions(data=data, out=out, steps=3, batch_size=2, warmup=1, val_every=3, preset="small")
    )
    trainer.run()
    flat = torch.cat([p.detach().flatten() for p in trainer.model.parameters()])
    torch.save(flat, f"{out}/params-{rank}.pt")
    torch.distributed.destroy_process_group()


def test_ddp_two_gloo_ranks_stay_in_sync(tmp_path):
    data = write_demo_dir(tmp_path / "demos")
    out = str(tmp_path / "ddp")
    os.makedirs(out)
    mp.spawn(_ddp_worker, args=(2, _free_port(), data, out), nprocs=2, join=True)
    a, b = (torch.load(f"{out}/params-{r}.pt") for r in (0, 1))
    assert torch.equal(a, b)
    log = [json.loads(line) for line in Path(out, "log.jsonl").read_text().splitlines()]
    assert log[-1]["step"] == 3  # rank 0 alone writes


def test_the_chunk_comes_from_the_train_options_not_the_simulator(tmp_path):
    from tacforcing.server.training.data import load_episodes
    from tacforcing.server.training.trainer import build_config

    episodes = load_episodes(write_demo_dir(tmp_path / "demos", episodes=1, length=12))
    cfg = build_config(
        episodes, TrainOptions(data="d", out="o", num_blocks=3, block_size=4, steps_per_block=6)
    )
    assert (cfg.num_blocks, cfg.block_size, cfg.steps_per_block) == (3, 4, 6)


def test_last_action_input_trains_on_the_action_before_each_chunk(tmp_path):
    from tacforcing.server.training.data import fit_norm_stats, load_episodes, make_chunk
    from tacforcing.server.training.trainer import build_config

    episodes = load_episodes(write_demo_dir(tmp_path / "demos", episodes=1, length=20))
    cfg = build_config(episodes, TrainOptions(data="d", out="o", last_action_input=True))
    ep, norm = episodes[0], fit_norm_stats(episodes)
    d_s, d_a = ep.proprio.shape[1], ep.actions.shape[1]
    assert cfg.last_action_input and cfg.state_dim == d_s + d_a + 1
    first, later = make_chunk(ep, 0, cfg, norm)["proprio"], make_chunk(ep, 7, cfg, norm)["proprio"]
    assert first.shape == later.shape == (cfg.state_dim,)
    np.testing.assert_array_equal(first[d_s:], 0.0)  # an episode's first chunk: no command yet, flag 0
    np.testing.assert_allclose(later[d_s : d_s + d_a], norm.normalize_actions(ep.actions[6]))
    assert later[-1] == 1.0
    np.testing.assert_allclose(later[:d_s], norm.normalize_proprio(ep.proprio[7]))
    plain = build_config(episodes, TrainOptions(data="d", out="o"))
    assert plain.state_dim == d_s and make_chunk(ep, 7, plain, norm)["proprio"].shape == (d_s,)


def test_a_last_action_run_trains_and_serves(tmp_path):
    data = write_demo_dir(tmp_path / "demos", episodes=2, length=24)
    Trainer(options(tmp_path, data, last_action_input=True)).run()
    model, _, _ = load_checkpoint(tmp_path / "run" / "checkpoint")
    assert (
        model.config.last_action_input
        and model.context_encoder.proprio_proj[0].in_features == model.config.state_dim
    )


def test_a_relative_run_saves_its_offset_statistics_and_serves(tmp_path):
    from tacforcing.server.model import TacForcingPolicy, fake_observation

    data = write_demo_dir(tmp_path / "demos", episodes=2, length=24)
    Trainer(options(tmp_path, data, relative_actions=True)).run()
    policy = TacForcingPolicy.from_pretrained(tmp_path / "run" / "checkpoint")
    assert policy.config.relative_actions and policy.config.last_action_input and policy.norm.relative
    obs, touch = fake_observation(policy.config, np.random.default_rng(0))
    _, block = policy.start(
        {**obs, "last_action": np.zeros(policy.config.action_dim, np.float32)}, touch, seed=0
    )
    assert block.shape == (policy.config.block_size, policy.config.action_dim) and np.isfinite(block).all()
