"""Training from a LeRobot v3 folder: streamed from disk, and the same chunks as the npz path."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

pytest.importorskip("pyarrow")
pytest.importorskip("cv2")

from tacforcing.server.model import load_checkpoint  # noqa: E402
from tacforcing.server.training.data import ChunkSampler, fit_norm_stats, load_episodes, split_episodes  # noqa: E402
from tacforcing.server.training.random_demos import write_random_demos  # noqa: E402
from tacforcing.server.training.streaming import (  # noqa: E402
    StreamingChunkSampler,
    disk_episodes,
    fit_norm_disk,
    split_disk,
)
from tacforcing.server.training.trainer import Trainer, TrainOptions, build_config  # noqa: E402
from tacforcing.sim.lerobot_collect import export_npz  # noqa: E402


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    npz = write_random_demos(root / "npz", episodes=6, length=23)
    export_npz(npz, str(root / "lerobot"), progress=False)
    return npz, str(root / "lerobot")


def _opts(data, out, **kw) -> TrainOptions:
    base = dict(data=data, out=str(out), steps=4, batch_size=4, warmup=2, val_every=2, preset="small")
    return TrainOptions(**{**base, **kw})


def test_split_norm_and_validation_batches_match_the_npz_path(folders, tmp_path):
    npz, lerobot = folders
    mem_train, mem_val = split_episodes(load_episodes(npz), 0.1, seed=3)
    disk_train, disk_val = split_disk(disk_episodes(lerobot), 0.1, seed=3)
    assert len(disk_train) == len(mem_train) and len(disk_val) == len(mem_val)
    assert all(np.array_equal(disk_train[i].actions, mem_train[i].actions) for i in range(len(mem_train)))
    mem_norm, disk_norm = fit_norm_stats(mem_train), fit_norm_disk(disk_train)
    np.testing.assert_array_equal(disk_norm.action_mean, mem_norm.action_mean)
    np.testing.assert_array_equal(disk_norm.proprio_std, mem_norm.proprio_std)
    cfg = build_config(mem_train, _opts(npz, tmp_path))
    mem = ChunkSampler(mem_train, cfg, mem_norm, seed=0, start_stride=5).fixed_batches(4, 2, seed=1)
    disk = StreamingChunkSampler(disk_train, cfg, disk_norm, seed=0, start_stride=5).fixed_batches(
        4, 2, seed=1
    )
    for a, b in zip(mem, disk, strict=True):
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_streaming_holds_a_few_episodes_and_visits_them_all(folders, tmp_path):
    episodes = disk_episodes(folders[1])
    loads: list[int] = []
    original = episodes.demos.load

    def counting(i):
        loads.append(i)
        return original(i)

    episodes.demos.load = counting
    cfg = build_config(episodes, _opts(folders[1], tmp_path))
    loads.clear()
    sampler = StreamingChunkSampler(episodes, cfg, fit_norm_disk(episodes), seed=0, resident=2)
    assert loads == []  # nothing is read before the first batch
    for _ in range(8):
        batch = sampler.sample(3)
        assert batch["actions"].shape == (3, cfg.horizon, cfg.action_dim)
        assert len(sampler._pool) == 2
    sampler.close()
    assert set(loads) == set(range(len(episodes)))  # one pass over the folder and more
    assert len(loads) <= 2 + 8 + 1  # the pool, one swap per batch, one read ahead


def test_train_runs_on_a_lerobot_folder(folders, tmp_path):
    Trainer(_opts(folders[1], tmp_path / "run", steps=2, warmup=1)).run()
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [2] and np.isfinite(log[0]["val_loss"])
    model, norm, meta = load_checkpoint(tmp_path / "run" / "checkpoint")
    assert model.config.image_size == (16, 16) and model.config.num_fingertips == 4
    assert meta["train_options"]["data"] == folders[1]
