"""Chunk samples from recorded demonstrations (the simulator's ``tacforcing-sim-demos/4`` format).

A sample starts at any control step t of an episode: the cameras, proprio and instruction at t,
the actions t … t+H−1 and the tactile frames observed after each executed block, t + k·B for
k = 0 … K−1. Past the episode's end actions repeat the last one and frames clamp to the last frame
(the robot holds). All episodes of an npz folder are held in memory as uint8/float32 arrays: 200
short episodes of 32 px images are a few hundred MB. A LeRobot v3 folder is streamed from disk
instead (:mod:`.streaming`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from tacforcing.server.model import ModelConfig, NormStats
from tacforcing.server.model.instructions import encode_instructions


@dataclass
class Episode:
    images: np.ndarray  # (T, cams, h, w, 3) uint8
    proprio: np.ndarray  # (T, d_s) float32
    actions: np.ndarray  # (T, d_a) float32
    tactile: np.ndarray  # (T, M, C, h, w) float32
    instruction: str
    task: str
    # A frozen backbone's features at frames 0, s, 2s, … (s = feature_stride), when cached (features.py)
    context_features: np.ndarray | None = None
    feature_stride: int = 1


def load_episodes(data_dir: str, successful_only: bool = True) -> list[Episode]:
    """Every sound episode of a demo folder; a corrupt one raises (never silently used). A failed
    episode is skipped unless its actions are expert labels of states another executor chose (DART,
    DAgger: `dataset.relabelled`)."""
    from tacforcing.sim.dataset import open_dataset, relabelled  # numpy-only reader of the format

    dataset = open_dataset(data_dir)
    episodes = []
    for i, entry in enumerate(dataset.episodes):
        if successful_only and not entry.get("success", True) and not relabelled(entry):
            continue
        ep = dataset.load(i)
        episodes.append(
            Episode(
                ep["images"],
                ep["proprio"].astype(np.float32),
                ep["actions"].astype(np.float32),
                ep["tactile"].astype(np.float32),
                ep["instruction"],
                entry["task"],
            )
        )
    if not episodes:
        raise ValueError(f"{data_dir}: no usable episodes")
    return episodes


def fit_norm_stats(episodes: list[Episode]) -> NormStats:
    return NormStats.fit(
        np.concatenate([e.actions for e in episodes]), np.concatenate([e.proprio for e in episodes])
    )


def split_order(count: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(train, validation) positions: whole episodes, at least one held out when there are two or more."""
    order = np.random.default_rng(seed).permutation(count)
    n_val = min(count - 1, max(1 if count > 1 else 0, round(val_fraction * count)))
    return order[n_val:], order[:n_val]


def split_episodes(
    episodes: list[Episode], val_fraction: float, seed: int
) -> tuple[list[Episode], list[Episode]]:
    """Hold out whole episodes (not steps) for validation, at least one when there are two or more."""
    train, val = split_order(len(episodes), val_fraction, seed)
    return [episodes[i] for i in train], [episodes[i] for i in val]


def make_chunk(ep: Episode, t: int, cfg: ModelConfig, norm: NormStats) -> dict[str, np.ndarray]:
    """The training chunk starting at step ``t`` of ``ep`` (numpy, normalised)."""
    last = len(ep.actions) - 1
    steps = np.minimum(np.arange(t, t + cfg.horizon), last)
    frames = np.minimum(t + np.arange(cfg.num_blocks) * cfg.block_size, last)
    before = ep.actions[t - 1] if t else None  # the last command before the chunk (none at the start)
    sample = {
        "images": ep.images[t],
        "proprio": norm.model_state(ep.proprio[t], before, cfg.last_action_input),
        "actions": norm.normalize_chunk(ep.actions[steps], before),
        "tactile": ep.tactile[frames],
        "instruction": ep.instruction,
    }
    if getattr(ep, "context_features", None) is not None:  # a frozen backbone's cached features
        if t % ep.feature_stride:
            raise ValueError(f"no cached features at t={t} (cached every {ep.feature_stride} frames)")
        sample["context_features"] = np.asarray(ep.context_features[t // ep.feature_stride])
    return sample


def collate(
    chunks: list[dict[str, np.ndarray]], instructions: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """Chunks as one model-ready batch (``instructions``: text -> encoded bytes)."""
    images = torch.from_numpy(np.stack([c["images"] for c in chunks])).permute(0, 1, 4, 2, 3).float() / 255.0
    batch = {
        "images": images,
        "proprio": torch.from_numpy(np.stack([c["proprio"] for c in chunks])),
        "actions": torch.from_numpy(np.stack([c["actions"] for c in chunks])),
        "tactile": torch.from_numpy(np.stack([c["tactile"] for c in chunks])),
        "instruction": torch.stack([instructions[c["instruction"]] for c in chunks]),
    }
    if "context_features" in chunks[0]:
        batch["context_features"] = torch.from_numpy(np.stack([c["context_features"] for c in chunks]))
    return batch


class ChunkSampler:
    """Random (episode, t) chunk batches, model-ready tensors; chunks start at t = 0 mod ``start_stride``."""

    def __init__(
        self, episodes: list[Episode], config: ModelConfig, norm: NormStats, seed: int, start_stride: int = 1
    ) -> None:
        if start_stride < 1:
            raise ValueError("start_stride must be >= 1")
        self.episodes, self.config, self.norm = episodes, config, norm
        self.index = np.array(
            [(e, t) for e, ep in enumerate(episodes) for t in range(0, len(ep.actions), start_stride)]
        )
        self.rng = np.random.default_rng(seed)
        self.instructions = {
            ep.instruction: encode_instructions([ep.instruction], config.max_instruction_bytes)[0]
            for ep in episodes
        }

    def __len__(self) -> int:
        return len(self.index)

    def sample(self, batch_size: int) -> dict[str, torch.Tensor]:
        rows = self.index[self.rng.integers(0, len(self.index), batch_size)]
        return self.collate([self.chunk(int(e), int(t)) for e, t in rows])

    def chunk(self, e: int, t: int) -> dict[str, np.ndarray]:
        return make_chunk(self.episodes[e], t, self.config, self.norm)

    def collate(self, chunks: list[dict[str, np.ndarray]]) -> dict[str, torch.Tensor]:
        return collate(chunks, self.instructions)

    def fixed_batches(self, batch_size: int, count: int, seed: int) -> list[dict[str, torch.Tensor]]:
        """The same validation batches every time they are asked for."""
        rng = np.random.default_rng(seed)
        rows = [self.index[rng.integers(0, len(self.index), batch_size)] for _ in range(count)]
        return [self.collate([self.chunk(int(e), int(t)) for e, t in r]) for r in rows]
