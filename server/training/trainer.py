"""`tacforcing train`: one trainer for every configuration of the ablation.

AdamW with warm-up and cosine decay, gradient clipping, EMA weights (what is evaluated and shipped),
periodic validation loss per block on held-out episodes, resumable from ``OUT/train_state.pt``.
Runs under ``torchrun`` with DistributedDataParallel (gloo on CPU, nccl on GPU): every rank draws
its own batches, rank 0 writes. Data: an npz demo folder (held in memory) or a LeRobot v3 folder
(``collect --format lerobot``; streamed from disk, :mod:`.streaming`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import signal
import threading
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist

from tacforcing.client.errors import UsageError, missing_path
from tacforcing.client.progress import Progress
from tacforcing.server.model import (
    ModelConfig,
    NormStats,
    TacForcingModel,
    instruction_limit,
)
from tacforcing.server.model.checkpoint import bundle_backbone, save_weights
from tacforcing.server.model.device import check_device
from tacforcing.server.training.data import (
    ChunkSampler,
    Episode,
    fit_norm_stats,
    load_episodes,
    split_episodes,
)
from tacforcing.server.training.devices import Placement, placement
from tacforcing.server.training.model_card import write_model_card
from tacforcing.server.training.optim import EMA, lr_at
from tacforcing.server.training.options import TrainOptions, parse_context_encoder
from tacforcing.server.training.streaming import (
    DiskEpisodes,
    StreamingChunkSampler,
    disk_episodes,
    fit_norm_disk,
    split_disk,
)

# Network sizes by name; the observation sizes always come from the data.
PRESETS = {
    "small": dict(d_model=96, num_heads=4, expert_layers=3, context_layers=1, cnn_channels=(16, 32, 48)),
    "default": {},
}


def build_config(
    episodes: list[Episode] | DiskEpisodes, opts: TrainOptions, instruction_bytes: int | None = None
) -> ModelConfig:
    """The chunk and schedule from ``opts``; observation sizes from the data (camera names and the
    control rate from the recording's spec); an instruction limit that holds every instruction of the
    data whole (``instruction_bytes``: the limit a resumed run was started with)."""
    from tacforcing.sim.spec import CAMERAS, SPEC  # names and rate of the recorded data

    ep = episodes[0]
    if instruction_bytes is None:
        instruction_bytes = instruction_limit(text for _, text in episode_labels(episodes))
    context_encoder, context_path = parse_context_encoder(opts.context_encoder)
    return ModelConfig(
        mode=opts.mode,
        context_encoder=context_encoder,
        context_path=context_path,
        context_lora_rank=opts.lora_rank,
        window=opts.window,
        strict_isolation=opts.strict_isolation,
        last_action_input=opts.last_action_input or opts.relative_actions,
        relative_actions=opts.relative_actions,
        progress_power=opts.progress_power,
        num_blocks=opts.num_blocks,
        block_size=opts.block_size,
        steps_per_block=opts.steps_per_block,
        action_dim=ep.actions.shape[1],
        proprio_dim=ep.proprio.shape[1],
        cameras=CAMERAS[: ep.images.shape[1]],
        image_size=tuple(ep.images.shape[2:4]),
        num_fingertips=ep.tactile.shape[1],
        tactile_channels=ep.tactile.shape[2],
        tactile_size=tuple(ep.tactile.shape[3:5]),
        control_hz=float(SPEC.control_hz),
        max_instruction_bytes=instruction_bytes,
        **PRESETS[opts.preset],
    )


def started_instruction_bytes(out: Path) -> int | None:
    """The instruction limit of a run already started in ``out`` (its config.json), so a resumed run
    keeps the shapes of its saved weights; None for a fresh run."""
    saved = out / "config.json"
    if not saved.exists():
        return None
    return int(json.loads(saved.read_text()).get("max_instruction_bytes", ModelConfig.max_instruction_bytes))


def episode_labels(episodes: list[Episode] | DiskEpisodes) -> list[tuple[str, str]]:
    """(task, instruction) of every episode, without loading a streamed dataset's frames."""
    if isinstance(episodes, DiskEpisodes):
        return [
            (str(episodes.entry(i).get("task", "")), episodes.instruction(i)) for i in range(len(episodes))
        ]
    return [(e.task, e.instruction) for e in episodes]


def check_instructions(instructions: list[str], config: ModelConfig) -> list[str]:
    """Instructions of the data longer than the model's limit (only a run started before the limit was
    sized from the data has any: they are truncated, as they were when it started)."""
    limit = config.max_instruction_bytes
    return sorted({text for text in instructions if len(text.encode("utf-8")) > limit})


def within_robot_limits(norm: NormStats) -> NormStats:
    """Served actions are clipped to the demonstrated range; the scripted experts sometimes ask for a
    little more than the robot's limits (the simulator clips), so intersect the range with them."""
    from dataclasses import replace

    from tacforcing.sim.spec import ACTION_HIGH, ACTION_LOW

    if norm.action_min is None or len(norm.action_min) != len(ACTION_LOW):
        return norm
    return replace(
        norm,
        action_min=np.maximum(norm.action_min, ACTION_LOW),
        action_max=np.minimum(norm.action_max, ACTION_HIGH),
    )


def _distributed(device: str) -> tuple[int, int, Placement]:
    """(rank, world, placement); under torchrun each rank takes its own GPU before the process group."""
    where = placement(device)
    check_device(where.device)  # one line with the fix, before torch asserts
    if where.cuda_index is not None:
        torch.cuda.set_device(where.cuda_index)
    if where.world > 1 and not dist.is_initialized():
        dist.init_process_group(where.backend)
    rank, world = (dist.get_rank(), dist.get_world_size()) if dist.is_initialized() else (0, 1)
    return rank, world, where


@torch.no_grad()
def validate(model: TacForcingModel, batches: list[dict[str, torch.Tensor]], seed: int) -> dict[str, object]:
    model.eval()
    g = torch.Generator(next(model.parameters()).device).manual_seed(seed)  # on the batches' device
    losses, blocks = [], []
    for batch in batches:
        loss, info = model.compute_loss(batch, generator=g)
        losses.append(loss.item())
        blocks.append(info["per_block"])
    model.train()
    return {"val_loss": sum(losses) / len(losses), "val_per_block": torch.stack(blocks).mean(0).tolist()}


def _split_data(opts: TrainOptions) -> tuple[list[Episode] | DiskEpisodes, Any, Any, NormStats, type]:
    """(all episodes, training split, validation split, their statistics, the sampler type): a
    LeRobot folder streamed from disk, an npz folder held in memory."""
    from tacforcing.sim.lerobot_format import is_lerobot_dataset

    if is_lerobot_dataset(opts.data):
        disk = disk_episodes(opts.data)
        train_eps, val_eps = split_disk(disk, 0.1, opts.seed)
        return disk, train_eps, val_eps, fit_norm_disk(train_eps), StreamingChunkSampler
    # npz: every episode in memory, exactly as before LeRobot folders existed
    episodes = load_episodes(opts.data)
    train_eps, val_eps = split_episodes(episodes, 0.1, opts.seed)
    return episodes, train_eps, val_eps, fit_norm_stats(train_eps), ChunkSampler


def _with_offsets(norm: NormStats, train_eps: Any, config: ModelConfig) -> NormStats:
    """Relative actions: the statistics of actions about the command before each chunk."""
    if not config.relative_actions:
        return norm
    actions = (
        [train_eps.low_dim(i)["actions"] for i in range(len(train_eps))]
        if isinstance(train_eps, DiskEpisodes)
        else [e.actions for e in train_eps]
    )
    mean, std = NormStats.fit_offsets(actions, config.horizon)
    return dataclasses.replace(norm, offset_mean=mean, offset_std=std)


class Trainer:
    def __init__(self, opts: TrainOptions) -> None:
        self.opts, self.out = opts, Path(opts.out)
        self.rank, self.world, where = _distributed(opts.device)
        self.device = where.device
        episodes, train_eps, val_eps, norm, sampler_type = _split_data(opts)
        labels = episode_labels(episodes)
        self.data_summary = {
            "episodes": len(labels),
            "tasks": dict(Counter(task for task, _ in labels)),
            "instructions": sorted({text for _, text in labels}),
        }
        self.config = build_config(episodes, opts, started_instruction_bytes(self.out))
        self.norm: NormStats = _with_offsets(within_robot_limits(norm), train_eps, self.config)
        self._warn_truncated([text for _, text in labels])
        torch.manual_seed(opts.seed)  # identical initial weights on every rank
        self.model = TacForcingModel(self.config).to(self.device).train()
        if opts.feature_cache:
            self._cache_features(episodes, opts.feature_cache)
        self.ema = EMA(self.model, opts.ema_decay)
        self.optim = torch.optim.AdamW(self.model.parameters(), lr=opts.lr, weight_decay=opts.weight_decay)
        ids = None if where.cuda_index is None else [where.cuda_index]
        self.ddp = (
            torch.nn.parallel.DistributedDataParallel(self.model, device_ids=ids)
            if self.world > 1
            else self.model
        )
        self._samplers(sampler_type, train_eps, val_eps)
        self.generator = torch.Generator(self.device).manual_seed(opts.seed * 1000 + self.rank)
        self.step = 0
        self._resume()

    def _warn_truncated(self, instructions: list[str]) -> None:
        too_long = check_instructions(instructions, self.config)
        if too_long and self.rank == 0:
            print(
                f"warning: this run's model takes {self.config.max_instruction_bytes} instruction bytes "
                f"(set when it started); {len(too_long)} instruction(s) of the data are longer and are "
                f"truncated, e.g. {too_long[0]!r}. A fresh --out sizes the limit from the data."
            )

    def _samplers(self, sampler_type: type, train_eps: Any, val_eps: Any) -> None:
        """The training sampler and the fixed validation batches."""
        opts = self.opts
        self.sampler = sampler_type(
            train_eps,
            self.config,
            self.norm,
            seed=opts.seed * 1000 + self.rank,
            start_stride=opts.start_stride,
        )
        # Validation chunks start at block boundaries, as evaluation's chunks do, whatever training uses.
        val_sampler = sampler_type(
            val_eps or train_eps, self.config, self.norm, seed=0, start_stride=self.config.block_size
        )
        self.val_batches = [
            {k: v.to(self.device) for k, v in b.items()}
            for b in val_sampler.fixed_batches(opts.batch_size, 4, seed=opts.seed)
        ]

    def _cache_features(self, episodes: list[Episode], folder: str) -> None:
        """Frozen backbone: its features at every chunk start either sampler uses, once, on disk."""
        if self.config.context_encoder != "hf":
            raise ValueError("--feature-cache needs --context-encoder hf:PATH (a frozen pretrained backbone)")
        if self.config.context_lora_rank:
            raise ValueError(
                "--lora-rank tunes the backbone, so its features change: train without --feature-cache"
            )
        from tacforcing.server.training.features import attach_features  # transformers loads here

        stride = math.gcd(self.opts.start_stride, self.config.block_size)  # training and validation starts
        computed = attach_features(
            self.model.context_encoder, episodes, folder, stride, self.config.max_instruction_bytes
        )
        if self.rank == 0:
            print(f"feature cache {folder}: {computed} of {len(episodes)} episodes computed, the rest reused")

    # ------------------------------------------------------------------ persistence
    def _state_path(self) -> Path:
        return self.out / "train_state.pt"

    def _resume(self) -> None:
        if not self._state_path().exists():
            return
        state = torch.load(self._state_path(), map_location=self.device, weights_only=True)
        self.model.load_state_dict(state["model"])
        self.ema.load_state_dict(state["ema"])
        self.optim.load_state_dict(state["optim"])
        self.generator.set_state(state["generator"].cpu())  # map_location may have moved it
        self.step = int(state["step"])
        if self.rank == 0:
            print(f"resumed from {self._state_path()} at step {self.step}")

    def _save(self) -> None:
        if self.rank != 0:
            return
        self.out.mkdir(parents=True, exist_ok=True)
        tmp = self._state_path().with_suffix(".tmp")
        torch.save(
            {
                "model": self.model.state_dict(),
                "ema": self.ema.state_dict(),
                "optim": self.optim.state_dict(),
                "generator": self.generator.get_state(),
                "step": self.step,
            },
            tmp,
        )
        os.replace(tmp, self._state_path())
        meta = {
            "train_options": asdict(self.opts),
            "step": self.step,
            "world_size": self.world,
            "data": self.data_summary,
        }
        shipped = self.out / "checkpoint"
        config = bundle_backbone(shipped, self.config) if self.opts.bundle_backbone else self.config
        write_model_card(save_weights(shipped, config, self.ema.state_dict(), self.norm, meta=meta))

    def _log(self, record: dict) -> None:
        if self.rank == 0:
            with open(self.out / "log.jsonl", "a") as f:
                f.write(json.dumps(record) + "\n")

    # ------------------------------------------------------------------ loop
    def train_step(self) -> float:
        o = self.opts
        for group in self.optim.param_groups:
            group["lr"] = lr_at(self.step, o.lr, o.final_lr, o.warmup, o.steps)
        batch = {k: v.to(self.device) for k, v in self.sampler.sample(o.batch_size).items()}
        loss, _ = self.ddp(batch, self.generator)
        self.optim.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), o.clip)
        self.optim.step()
        self.ema.update(self.model)
        self.step += 1
        return loss.item()

    def run(self) -> Path:
        o = self.opts
        self.out.mkdir(parents=True, exist_ok=True)
        if self.rank == 0:
            (self.out / "config.json").write_text(self.config.to_json())
        bar = Progress(o.steps, initial=self.step, enabled=self.rank == 0, unit="step")
        t0, done0 = time.perf_counter(), self.step
        with stop_requests() as stop:
            while self.step < o.steps:
                if stop:  # Ctrl-C or SIGTERM between two steps: keep what the run has learned
                    self._stopped(bar, stop[0])
                self._one_step(bar, t0, done0)
        bar.close()
        if dist.is_initialized():
            dist.barrier()
        return self.out / "checkpoint"

    def _stopped(self, bar: Progress, signum: int) -> None:
        bar.close()
        self._save()
        if self.rank == 0:
            print(f"stopped at step {self.step}: state saved to {self._state_path()} (run again to resume)")
        raise KeyboardInterrupt if signum == signal.SIGINT else SystemExit(128 + signum)

    def _one_step(self, bar: Progress, t0: float, done0: int) -> None:
        """One optimiser step; validation, a log record and the saved state every ``val_every``."""
        o = self.opts
        loss = self.train_step()
        rate = (self.step - done0) * o.batch_size * self.world / max(1e-9, time.perf_counter() - t0)
        bar.update(1, f"loss {loss:.3f} | {rate:.0f} samples/s")
        if self.step % o.val_every == 0 or self.step == o.steps:
            record = {
                "step": self.step,
                "loss": loss,
                "samples_per_s": rate,
                **validate(self.model, self.val_batches, o.seed),
            }
            self._log(record)
            self._save()


@contextlib.contextmanager
def stop_requests() -> Iterator[list[int]]:
    """A list that gets the signal number when SIGINT or SIGTERM arrives (the main thread's
    handlers, restored after): the loop stops between steps, never inside an optimiser step."""
    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, lambda signum, _frame: got.append(signum))
    try:
        yield got
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def check_data(data: Path) -> None:
    """UsageError unless ``data`` is a demonstration folder (npz manifest or LeRobotDataset)."""
    from tacforcing.sim.lerobot_format import is_lerobot_dataset

    if not data.exists():
        raise missing_path("demonstration folder", data)
    if (data / "manifest.json").exists() or is_lerobot_dataset(str(data)):
        return
    what = "a checkpoint folder" if (data / "config.json").exists() else "not a demonstration folder"
    raise UsageError(
        f"--data {str(data)!r} is {what}: pass a folder written by `tacforcing collect --out DIR`"
    )


def train_command(opts: TrainOptions) -> int:
    """`tacforcing train`: train (resuming), print the checkpoint's path on rank 0; 0 on success."""
    check_data(Path(opts.data))
    parse_context_encoder(opts.context_encoder)  # a misspelt encoder fails before any data loads
    trainer = Trainer(opts)
    path = trainer.run()
    if trainer.rank == 0:
        print(f"checkpoint: {path}")
    return 0
