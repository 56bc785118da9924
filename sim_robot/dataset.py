"""On-disk demonstrations: one compressed .npz per episode plus a manifest.json (numpy only).

Layout of DIR:
  manifest.json            {"format": "tacforcing-sim-demos/4", "episodes": [entry, ...]}
  <task>/ep_<seed>.npz     np.savez_compressed arrays, step t = the observation before action t:
      images (T, 3, h, w, 3) uint8  cameras in SPEC.cameras order
      proprio (T, D_s) float32, actions (T, D_a) float32, tactile (T, 4, 5, 16, 16) float32
      instruction () str, success () bool
An entry: file, task, seed, hidden, success, failure, length, sha256 (of the file's bytes); when
the expert did not execute its own commands also `execution_noise` (DART: the commands plus this
noise ran, sim_robot/dart.py) or `executor: "policy"` (DAgger: a policy's rollout, `round`, `model_id`);
`actions` are the expert's labels either way.
Both files are written to a temporary name and renamed, so a crash leaves no half-written episode
under its final name; `load` checks the checksum and the shapes and raises CorruptEpisodeError.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tacforcing.sim.spec import SIMULATOR_VERSION

FORMAT = f"tacforcing-sim-demos/{SIMULATOR_VERSION}"
ARRAYS = ("images", "proprio", "actions", "tactile")


class CorruptEpisodeError(RuntimeError):
    """An episode file is missing, truncated, altered or inconsistent with the manifest."""


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(root: Path) -> dict[str, Any]:
    path = root / "manifest.json"
    if not path.exists():
        return {"format": FORMAT, "episodes": []}
    manifest = json.loads(path.read_text())
    if manifest.get("format") != FORMAT:  # /1 and /2 were recorded by earlier simulators: never mix them
        raise CorruptEpisodeError(
            f"{path}: format {manifest.get('format')!r}, this simulator records {FORMAT!r}; record again"
        )
    return manifest


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    tmp = root / "manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, root / "manifest.json")


def save_episode(root: Path, rel: str, arrays: dict[str, np.ndarray]) -> str:
    """Write one episode atomically; returns its sha256."""
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    return sha256(path)


def relabelled(entry: dict[str, Any]) -> bool:
    """The expert labelled states that something else chose (noisy commands, a policy's rollout): its
    labels hold in a failed episode too, and the states before a failure are the ones worth learning."""
    return bool(entry.get("execution_noise")) or entry.get("executor", "expert") != "expert"


@dataclass
class Dataset:
    root: Path
    episodes: list[dict[str, Any]]

    def __len__(self) -> int:
        return len(self.episodes)

    def load(self, index: int) -> dict[str, Any]:
        """Episode `index` as arrays; raises CorruptEpisodeError rather than return damaged data."""
        entry = self.episodes[index]
        path = self.root / entry["file"]
        if not path.exists():
            raise CorruptEpisodeError(f"{path}: missing (episode {index}, seed {entry['seed']})")
        if sha256(path) != entry["sha256"]:
            raise CorruptEpisodeError(f"{path}: checksum mismatch (truncated or altered file)")
        try:
            with np.load(path, allow_pickle=False) as z:
                out = {k: z[k] for k in (*ARRAYS, "instruction", "success")}
        except Exception as exc:  # zip/npy damage that kept the checksum would be a manifest bug
            raise CorruptEpisodeError(f"{path}: unreadable ({exc})") from exc
        lengths = {k: len(out[k]) for k in ARRAYS}
        if set(lengths.values()) != {entry["length"]}:
            raise CorruptEpisodeError(f"{path}: lengths {lengths} != manifest length {entry['length']}")
        out["instruction"], out["success"] = str(out["instruction"]), bool(out["success"])
        return out

    def verify(self) -> list[str]:
        """Check every episode; returns one message per bad episode (empty when all are sound)."""
        return unreadable_episodes(self.load, len(self))


def unreadable_episodes(load: Callable[[int], object], count: int) -> list[str]:
    """One message per episode index in ``range(count)`` that ``load`` rejects as corrupt."""
    bad = []
    for i in range(count):
        try:
            load(i)
        except CorruptEpisodeError as exc:
            bad.append(str(exc))
    return bad


def open_dataset(root: str | os.PathLike) -> Dataset:
    """The episodes listed in DIR/manifest.json (files on disk but not listed are partial: ignored)."""
    root = Path(root)
    if not (root / "manifest.json").exists():
        raise FileNotFoundError(f"{root}: no manifest.json (not a tacforcing demo directory)")
    return Dataset(root, read_manifest(root)["episodes"])
