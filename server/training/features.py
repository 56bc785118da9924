"""Frozen-backbone training: the VLM's features of every chunk start, computed once and kept on disk.

A frozen backbone maps (cameras, instruction) to the same features at every epoch, so an
ablation-style run computes them once (``--feature-cache DIR``) and trains the projection and the
expert from them. One ``.npy`` per episode, named by a hash of the backbone folder, the prefix
length, the frame stride and the episode's content: a changed backbone or episode is recomputed,
never silently reused. Loaded memory-mapped, so a large cache need not fit in RAM.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import torch

from tacforcing.server.model.hf_context import HFContextEncoder
from tacforcing.server.model.instructions import encode_instructions
from tacforcing.server.training.data import Episode

_BATCH = 16  # frames per backbone call while filling the cache


def backbone_fingerprint(folder: str | Path) -> str:
    """Hash of a model folder's small files and the names and sizes of its weight files."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).iterdir()):
        if path.is_file():
            big = path.suffix in (".safetensors", ".bin")
            h.update(path.name.encode() + (str(path.stat().st_size).encode() if big else path.read_bytes()))
    return h.hexdigest()


def _cache_name(encoder: HFContextEncoder, fingerprint: str, episode: Episode, stride: int) -> str:
    h = hashlib.sha256(f"{fingerprint}|{encoder.seq_len}|{stride}|{episode.instruction}".encode())
    h.update(np.ascontiguousarray(episode.images).data)
    return h.hexdigest()[:32] + ".npy"


def episode_features(encoder: HFContextEncoder, episode: Episode, stride: int, max_bytes: int) -> np.ndarray:
    """(ceil(T / stride), seq_len, width) float32: the backbone at frames 0, stride, 2·stride, …"""
    frames = episode.images[::stride]
    text = encode_instructions([episode.instruction], max_bytes)
    out = []
    for i in range(0, len(frames), _BATCH):
        images = torch.from_numpy(np.ascontiguousarray(frames[i : i + _BATCH])).permute(0, 1, 4, 2, 3)
        images = images.float() / 255.0
        out.append(encoder.features(images, text.expand(len(images), -1)).cpu().numpy())
    return np.concatenate(out)


def attach_features(
    encoder: HFContextEncoder, episodes: list[Episode], folder: str | Path, stride: int, max_bytes: int
) -> int:
    """Give every episode its cached features (computing the missing ones); returns how many were computed."""
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    fingerprint = backbone_fingerprint(encoder.path)
    computed = 0
    for episode in episodes:
        path = root / _cache_name(encoder, fingerprint, episode, stride)
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npy")
            np.save(tmp, episode_features(encoder, episode, stride, max_bytes))
            os.replace(tmp, path)
            computed += 1
        episode.context_features, episode.feature_stride = np.load(path, mmap_mode="r"), stride
    return computed
