"""The DAgger folder on disk: the aggregate episode store, each round's frozen training manifest,
and the store that adds a round's labelled rollouts one episode at a time (layout: :mod:`.dagger`)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from tacforcing.sim.dart import ARM_CHANNELS, GRIP_CHANNELS
from tacforcing.sim.dataset import read_manifest, save_episode, write_manifest

DATA = "data"


def seed_data(data: Path, demos: str) -> None:
    """The aggregate folder starts as the demonstrations, as round 0 (hard links; copies across
    file systems). Its manifest is written last: an interrupted start links again."""
    if (data / "manifest.json").exists():
        return
    src = Path(demos)
    if not (src / "manifest.json").exists():
        raise FileNotFoundError(f"{src}: no manifest.json (DAgger starts from an npz demonstration folder)")
    entries = []
    for entry in read_manifest(src)["episodes"]:
        target = data / entry["file"]
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".link.tmp")
        tmp.unlink(missing_ok=True)
        try:
            os.link(src / entry["file"], tmp)
        except OSError:
            shutil.copy2(src / entry["file"], tmp)
        os.replace(tmp, target)
        entries.append({**entry, "round": 0})
    manifest = read_manifest(data)
    write_manifest(data, {**manifest, "episodes": entries})


def round_view(root: Path, r: int) -> Path:
    """Round ``r``'s training manifest: every episode of rounds 0 … r, frozen the first time."""
    view = root / f"round_{r}" / DATA
    if not (view / "manifest.json").exists():
        store = read_manifest(root / DATA)
        entries = [
            {**e, "file": f"../../{DATA}/{e['file']}"} for e in store["episodes"] if e.get("round", 0) <= r
        ]
        view.mkdir(parents=True, exist_ok=True)
        write_manifest(view, {"format": store["format"], "episodes": entries})
    return view


def label_gap_mm(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    """Mean |policy command − expert label| over the episode, in mm, per channel group."""
    gap = np.abs(arrays["executed"] - arrays["actions"]) * 1e3
    return {
        "grip": float(gap[:, list(GRIP_CHANNELS)].mean()),
        "arm": float(gap[:, list(ARM_CHANNELS)].mean()),
    }


class RolloutStore:
    """Stores labelled rollouts of one round into the aggregate folder, one episode at a time."""

    def __init__(self, data: Path, r: int, model_id: str) -> None:
        self.data, self.round, self.model_id = data, r, model_id
        self.manifest = read_manifest(data)

    def rollouts(self) -> list[dict[str, Any]]:
        return [e for e in self.manifest["episodes"] if e.get("round") == self.round]

    def done(self, task: str) -> set[int]:
        return {
            e["seed"] for e in self.manifest["episodes"] if e.get("round") == self.round and e["task"] == task
        }

    def sink(self, task: str):  # noqa: ANN201 - the robot's EpisodeSink for ``task``
        def store(seed: int, arrays: dict[str, np.ndarray], info: dict[str, Any]) -> None:
            rel = f"dagger/round_{self.round}/{task}/ep_{seed:06d}.npz"
            entry = {
                "file": rel,
                "task": task,
                "seed": seed,
                "hidden": info.get("hidden", {}),
                "success": bool(info.get("success")),
                "failure": info.get("failure"),
                "length": int(len(arrays["actions"])),
                "sha256": save_episode(self.data, rel, arrays),
                "executor": "policy",
                "round": self.round,
                "model_id": self.model_id,
                "label_gap_mm": label_gap_mm(arrays),
                "reactions": info.get("reactions", []),
            }
            self.manifest["episodes"].append(entry)
            write_manifest(self.data, self.manifest)  # after every episode: a resume starts here

        return store
