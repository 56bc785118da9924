"""Checkpoints: ``model.safetensors`` + ``config.json`` + ``normalization.json`` in one folder.

Loadable without any training code: the config rebuilds the model, safetensors holds the weights
(no pickle), the statistics (de)normalise proprio and actions. ``README.md`` is the model card
(:mod:`tacforcing.server.training.model_card`), which training writes beside every checkpoint it saves.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from tacforcing.client.errors import UsageError, missing_path
from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.normalization import NormStats
from tacforcing.server.model.tacforcing import TacForcingModel

WEIGHTS, CONFIG, NORM, META = "model.safetensors", "config.json", "normalization.json", "meta.json"
BUNDLED_BACKBONE = "backbone"  # a copy of the base VLM inside the checkpoint, only when asked for
REQUIRED = (WEIGHTS, CONFIG, NORM)
RUN_CHECKPOINT = "checkpoint"  # where `tacforcing train --out RUN` writes its checkpoint: RUN/checkpoint


class CheckpointNotFound(UsageError, FileNotFoundError):
    """A path that holds no checkpoint; the message names the folder to pass instead."""


def find_checkpoint(directory: str | Path) -> Path:
    """``directory`` when it is a checkpoint folder; else :class:`CheckpointNotFound` with the fix (a
    near name when it does not exist, ``RUN/checkpoint`` when it is a training run folder)."""
    folder = Path(directory)
    if not folder.is_dir():
        raise CheckpointNotFound(str(missing_path("checkpoint folder", folder)))
    missing = [name for name in REQUIRED if not (folder / name).exists()]
    if not missing:
        return folder
    inner = folder / RUN_CHECKPOINT
    if all((inner / name).exists() for name in REQUIRED):
        raise CheckpointNotFound(f"{folder} is a training run folder, not a checkpoint: pass {inner}")
    if (folder / "log.jsonl").exists() or (folder / "train_state.pt").exists():
        raise CheckpointNotFound(
            f"{folder} is a training run folder without a checkpoint yet (train writes {inner} at "
            "every validation step)"
        )
    raise CheckpointNotFound(f"{folder} is not a TacForcing checkpoint: missing {missing}")


def save_checkpoint(
    directory: str | Path, model: TacForcingModel, norm: NormStats, meta: dict | None = None
) -> Path:
    return save_weights(directory, model.config, model.state_dict(), norm, meta)


def save_weights(
    directory: str | Path,
    config: ModelConfig,
    weights: dict[str, torch.Tensor],
    norm: NormStats,
    meta: dict | None = None,
) -> Path:
    """A checkpoint from a state dict (e.g. EMA weights) without building a second model: a frozen
    pretrained backbone is not in the state dict and is not loaded again for it."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in weights.items()}
    save_file(state, str(out / WEIGHTS))
    (out / CONFIG).write_text(config.to_json())
    (out / NORM).write_text(json.dumps(norm.to_dict()))
    (out / META).write_text(json.dumps(meta or {}, indent=2, sort_keys=True))
    return out


def bundle_backbone(directory: str | Path, config: ModelConfig) -> ModelConfig:
    """Copy the base VLM folder into the checkpoint (once) and point the config at it, relative to
    the checkpoint: for a checkpoint that must serve without the base weights' own folder."""
    if config.context_path is None:
        raise ValueError("only a checkpoint with a pretrained context encoder has base weights to bundle")
    target = Path(directory) / BUNDLED_BACKBONE
    if not target.exists():
        shutil.copytree(config.context_path, target)
    return config.replace(context_path=BUNDLED_BACKBONE)


def model_id(directory: str | Path) -> str:
    """A short content hash of the weights and config: what the server reports as its model id."""
    folder = Path(directory)
    digest = hashlib.sha256((folder / WEIGHTS).read_bytes() + (folder / CONFIG).read_bytes()).hexdigest()
    return digest[:12]


def load_checkpoint(
    directory: str | Path, device: str = "cpu", **config_changes: object
) -> tuple[TacForcingModel, NormStats, dict]:
    """Model, normalisation and metadata; ``config_changes`` (e.g. ``steps_per_block``, a sampling
    choice the weights do not fix, or ``context_path``, where the base VLM weights are on this
    machine) build the model from a changed copy of the saved config."""
    folder = find_checkpoint(directory)
    config = ModelConfig.from_dict(json.loads((folder / CONFIG).read_text()))
    if config.context_path is not None and not Path(config.context_path).is_absolute():
        config = config.replace(context_path=str(folder / config.context_path))  # bundled: inside
    config = config.replace(**config_changes)
    model = TacForcingModel(config)
    model.load_state_dict(load_file(str(folder / WEIGHTS), device="cpu"))
    meta = json.loads((folder / META).read_text()) if (folder / META).exists() else {}
    norm = NormStats.from_dict(json.loads((folder / NORM).read_text()))
    return model.to(device).eval(), norm, meta
