"""``tacforcing train``'s options, written once: the trainer reads them and the command line is
derived from them (:func:`tacforcing.client.options.add_options`). Light: no torch here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.server.model.config import MODES, ModelConfig

_MODEL = ModelConfig.__dataclass_fields__  # the model's own defaults, not restated here
PRESET_NAMES = ("small", "default")


def parse_context_encoder(spec: str) -> tuple[str, str | None]:
    """``--context-encoder``: "scratch" or "hf:PATH" → (name, absolute PATH or None)."""
    name, _, path = spec.partition(":")
    if name == "scratch" and not path:
        return "scratch", None
    from tacforcing.client.errors import UsageError  # a ValueError: the CLI prints one line
    from tacforcing.server.model.backbone_folder import check_backbone_folder

    if name == "hf" and path:
        return "hf", str(check_backbone_folder(Path(path).expanduser().resolve()))
    raise UsageError(f"--context-encoder must be 'scratch' or 'hf:PATH' (a local model folder), got {spec!r}")


def _model_default(name: str, help: str, **meta: float) -> object:
    return field(default=_MODEL[name].default, metadata={"help": help, **meta})


@dataclass
class TrainOptions:
    data: str = field(
        metadata={
            "help": "demonstration folder written by `tacforcing collect` (npz, or --format lerobot: streamed)"
        }
    )
    out: str = field(metadata={"help": "run folder: checkpoint/, train_state.pt, log.jsonl"})
    mode: str = field(
        default=_MODEL["mode"].default, metadata={"help": "ablation configuration", "choices": sorted(MODES)}
    )
    preset: str = field(default="small", metadata={"help": "network size", "choices": PRESET_NAMES})
    num_blocks: int = _model_default("num_blocks", "K, blocks per chunk", min=1)  # type: ignore[assignment]
    block_size: int = _model_default("block_size", "B, actions per block", min=1)  # type: ignore[assignment]
    steps_per_block: int = _model_default("steps_per_block", "S, sampling steps per block", min=1)  # type: ignore[assignment]
    window: int | None = field(
        default=_MODEL["window"].default,
        metadata={"min": 1, "help": "schedule window w (1..K); unset = K, the paper schedule"},
    )
    strict_isolation: bool = _model_default(  # type: ignore[assignment]
        "strict_isolation", "far blocks are also masked from the next block's tokens (no EATA leak)"
    )
    last_action_input: bool = _model_default(  # type: ignore[assignment]
        "last_action_input",
        "the context also reads the last commanded action (continuous grips across chunk starts)",
    )
    relative_actions: bool = _model_default(  # type: ignore[assignment]
        "relative_actions",
        "write actions as offsets from the last commanded action (implies --last-action-input)",
    )
    start_stride: int = field(
        default=1,
        metadata={
            "min": 1,
            "help": "training chunks start at t = 0 mod STRIDE (B aligns them with the experts' "
            "block-boundary reactions; validation always uses block-aligned starts)",
        },
    )
    progress_power: float = _model_default(  # type: ignore[assignment]
        "progress_power",
        "train on progress p = u**POWER (1 = the paper; >1 trains the first blocks more)",
        above=0,
    )
    context_encoder: str = field(
        default=_MODEL["context_encoder"].default,
        metadata={
            "help": "scratch (small CNN, trains on a CPU) or hf:PATH, a local pretrained VLM folder "
            "(model_type idefics3, e.g. SmolVLM-256M-Instruct; frozen, our projection is trained); the checkpoint stores PATH"
        },
    )
    lora_rank: int = _model_default(  # type: ignore[assignment]
        "context_lora_rank", "hf encoder: also train LoRA adapters of this rank on the backbone's attention"
    )
    feature_cache: str | None = field(
        default=None,
        metadata={
            "help": "hf encoder: compute the frozen backbone's features once into this folder, train from them"
        },
    )
    bundle_backbone: bool = field(
        default=False,
        metadata={
            "help": "hf encoder: also copy the base VLM folder into the checkpoint (default: its path only)"
        },
    )
    steps: int = field(default=3000, metadata={"min": 1, "help": "optimiser steps"})
    batch_size: int = field(default=64, metadata={"min": 1})
    lr: float = field(default=1e-3, metadata={"above": 0})
    final_lr: float = 1e-4
    warmup: int = 200
    weight_decay: float = 1e-4
    clip: float = field(default=1.0, metadata={"above": 0, "help": "gradient-norm clip"})
    ema_decay: float = field(default=0.995, metadata={"max": 1})
    val_every: int = field(default=250, metadata={"min": 1, "help": "validate and save every N steps"})
    seed: int = 0
    device: str = "cpu"
