"""Training from a LeRobot v3 folder, streamed: episodes are read from disk when needed, never all.

:class:`DiskEpisodes` lists a folder's episodes from its metadata (lengths, instructions) and loads
one when asked. :class:`StreamingChunkSampler` keeps a pool of ``resident`` episodes in memory and
draws each batch's chunks from it, as :class:`~.data.ChunkSampler` does from all of them; after every
batch it replaces the longest-held episode with the next one of a shuffled pass over the folder,
read by a background thread while the model trains. Memory: ``resident`` + 1 episodes, whatever the
folder's size. The chunks themselves are built as for the npz path (:func:`~.data.make_chunk`).
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from tacforcing.server.model import ModelConfig, NormStats
from tacforcing.server.model.instructions import encode_instructions
from tacforcing.server.training.data import Episode, collate, make_chunk, split_order

RESIDENT = 16  # episodes in memory at once (200 demos of 32 px: ~1/12 of the npz path's memory)


@dataclass
class DiskEpisodes:
    """Some episodes of a demo folder (``demos``: a reader with ``episodes``, ``load``, ``load_low_dim``)."""

    demos: Any
    positions: list[int]

    def __len__(self) -> int:
        return len(self.positions)

    def entry(self, i: int) -> dict[str, Any]:
        return self.demos.episodes[self.positions[i]]

    def length(self, i: int) -> int:
        return int(self.entry(i)["length"])

    def instruction(self, i: int) -> str:
        return str(self.entry(i)["instruction"])

    def __getitem__(self, i: int) -> Episode:
        ep = self.demos.load(self.positions[i])
        return Episode(
            ep["images"],
            ep["proprio"],
            ep["actions"],
            ep["tactile"],
            ep["instruction"],
            self.entry(i)["task"],
        )

    def low_dim(self, i: int) -> dict[str, np.ndarray]:
        return self.demos.load_low_dim(self.positions[i])

    def subset(self, which: np.ndarray) -> DiskEpisodes:
        return DiskEpisodes(self.demos, [self.positions[int(i)] for i in which])


def disk_episodes(data_dir: str, successful_only: bool = True) -> DiskEpisodes:
    """The usable episodes of a LeRobot v3 folder written by ``tacforcing collect --format lerobot``."""
    from tacforcing.sim.lerobot_reader import open_lerobot

    demos = open_lerobot(data_dir)
    keep = [i for i, e in enumerate(demos.episodes) if not successful_only or e["success"]]
    if not keep:
        raise ValueError(f"{data_dir}: no usable episodes")
    return DiskEpisodes(demos, keep)


def split_disk(episodes: DiskEpisodes, val_fraction: float, seed: int) -> tuple[DiskEpisodes, DiskEpisodes]:
    train, val = split_order(len(episodes), val_fraction, seed)
    return episodes.subset(train), episodes.subset(val)


def fit_norm_disk(episodes: DiskEpisodes) -> NormStats:
    """Normalisation statistics from the actions and proprio columns alone (no images are read)."""
    parts = [episodes.low_dim(i) for i in range(len(episodes))]
    return NormStats.fit(
        np.concatenate([p["actions"] for p in parts]), np.concatenate([p["proprio"] for p in parts])
    )


class StreamingChunkSampler:
    """Random chunk batches from a pool of resident episodes that moves through the folder."""

    def __init__(
        self,
        episodes: DiskEpisodes,
        config: ModelConfig,
        norm: NormStats,
        seed: int,
        start_stride: int = 1,
        resident: int = RESIDENT,
    ) -> None:
        if start_stride < 1:
            raise ValueError("start_stride must be >= 1")
        self.episodes, self.config, self.norm, self.stride = episodes, config, norm, start_stride
        self.rng = np.random.default_rng(seed)
        texts = {episodes.instruction(i) for i in range(len(episodes))}
        self.instructions = {
            t: encode_instructions([t], config.max_instruction_bytes)[0] for t in sorted(texts)
        }
        self.resident = min(resident, len(episodes))
        self._order: deque[int] = deque()
        self._pool: deque[Episode] = deque()  # filled by the first sample() (validation never samples)
        self._loader: ThreadPoolExecutor | None = None
        self._pending: Future[Episode] | None = None

    def _fill(self) -> None:
        self._pool.extend(self._load(self._next()) for _ in range(self.resident))
        if len(self.episodes) > self.resident:  # else every episode is resident: nothing to stream
            self._loader = ThreadPoolExecutor(1, thread_name_prefix="episode-reader")
            self._pending = self._loader.submit(self._load, self._next())

    def __len__(self) -> int:
        """Chunk starts in the whole folder (as :class:`~.data.ChunkSampler` counts them)."""
        return sum(len(range(0, self.episodes.length(i), self.stride)) for i in range(len(self.episodes)))

    def _next(self) -> int:
        if not self._order:  # a new shuffled pass over the folder
            self._order.extend(int(i) for i in self.rng.permutation(len(self.episodes)))
        return self._order.popleft()

    def _load(self, i: int) -> Episode:
        return self.episodes[i]

    def sample(self, batch_size: int) -> dict[str, torch.Tensor]:
        if not self._pool:
            self._fill()
        starts = [len(range(0, len(ep.actions), self.stride)) for ep in self._pool]
        weights = np.asarray(starts, np.float64) / sum(starts)  # every resident chunk start equally likely
        picks = self.rng.choice(len(self._pool), size=batch_size, p=weights)
        chunks = []
        for p in picks:
            ep = self._pool[int(p)]
            t = int(self.rng.integers(0, starts[int(p)])) * self.stride
            chunks.append(make_chunk(ep, t, self.config, self.norm))
        self._rotate()
        return collate(chunks, self.instructions)

    def _rotate(self) -> None:
        if self._pending is None or self._loader is None:
            return
        self._pool.popleft()
        self._pool.append(self._pending.result())
        self._pending = self._loader.submit(self._load, self._next())

    def fixed_batches(self, batch_size: int, count: int, seed: int) -> list[dict[str, torch.Tensor]]:
        """The same validation batches every time, reading each episode they need once."""
        rng = np.random.default_rng(seed)
        index = [
            (e, t) for e in range(len(self.episodes)) for t in range(0, self.episodes.length(e), self.stride)
        ]
        rows = [[index[int(k)] for k in rng.integers(0, len(index), batch_size)] for _ in range(count)]
        chunks: dict[tuple[int, int], dict[str, np.ndarray]] = {}
        for e in sorted({e for batch in rows for e, _ in batch}):
            ep = self.episodes[e]
            for t in {t for batch in rows for e2, t in batch if e2 == e}:
                chunks[(e, t)] = make_chunk(ep, t, self.config, self.norm)
        return [collate([chunks[r] for r in batch], self.instructions) for batch in rows]

    def close(self) -> None:
        if self._loader is not None:
            self._loader.shutdown(wait=True, cancel_futures=True)
