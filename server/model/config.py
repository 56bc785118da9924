"""Model configuration: every size and the ablation switch. Plain data, no torch, JSON round-trip."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# The paper's ablation (section 4.3), one code path. Each mode is (synchronous, tactile, eata).
MODES: dict[str, tuple[bool, str, bool]] = {
    "base": (True, "none", False),  # standard expert, one flow time, no touch
    "fixed_tactile": (True, "initial", False),  # standard expert, initial touch for the whole chunk
    "no_eata": (False, "refreshed", False),  # streaming, refreshed touch seen by every block
    "tacforcing": (False, "refreshed", True),  # streaming + execution-aware tactile attention
}


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of the observation, the chunk and the networks.

    H = K·B actions per chunk, N = K·S expert evaluations per chunk. ``window`` w (1…K) is the
    windowed schedule (beyond the paper): block k is denoised over progress [max(0, k−w), k] in block
    units; w = K (``None``) is exactly the paper's schedule.
    """

    mode: str = "tacforcing"
    # chunk and schedule
    num_blocks: int = 10  # K
    block_size: int = 5  # B
    steps_per_block: int = 2  # S
    window: int | None = None  # w; None means K (paper schedule)
    strict_isolation: bool = False  # far blocks also masked from the next block's tokens
    # Training progress p = u**progress_power, u ~ U[0, 1). 1 is the paper. Under the paper's schedule
    # block k is trained only while p < k/K, so block 1 — the one executed first — sees 1/K of the
    # samples; a power > 1 moves samples towards early progress (2: block 1 gets √(1/K) of them).
    progress_power: float = 1.0
    # Sampling temperature: the chunk's initial noise is noise_scale · ε, ε ~ N(0, I). 1 samples the
    # trained distribution; below 1 trades the sampler's spread for precision. An inference setting
    # (training ignores it), chosen on validation scenes like the window.
    noise_scale: float = 1.0
    # Chunk-start continuity (server/model/continuity.py): the first C actions of a chunk are
    # inpainted toward the robot's last commanded action (weight 1 → 0 across them). An inference
    # setting like noise_scale, chosen on validation scenes; 0 = off (the paper).
    continuity_actions: int = 0
    # The context also reads the robot's last commanded action (normalised) and a flag that one exists
    # (0 at an episode's start). A position-servoed gripper pressing an object holds its target past
    # the contact, which joint positions cannot show: without it a chunk's first block guesses the
    # grip. The server supplies it from the session's last block sent. Old configs lack it: off.
    last_action_input: bool = False
    # The expert writes each action relative to that last commanded action (zero where there is none:
    # an episode's first chunk, the home command), z-scored by the spread of such offsets, instead of
    # the absolute target z-scored over the whole range: holding a grip is then offset 0, and the
    # model's error scales with how far actions move within a chunk, not with the whole workspace.
    # Needs last_action_input. Old configs lack it: absolute.
    relative_actions: bool = False
    # observation: the simulated robot's (the model may not import the simulator; that they agree is
    # tests/test_option_defaults.py's to hold)
    action_dim: int = 16
    proprio_dim: int = 32
    cameras: tuple[str, ...] = ("top", "left_wrist", "right_wrist")
    image_size: tuple[int, int] = (64, 64)
    num_fingertips: int = 4  # M
    tactile_channels: int = 5  # the simulator's: normal, shear x, shear y (N), slip x, slip y (m/s)
    tactile_size: tuple[int, int] = (16, 16)
    max_instruction_bytes: int = 64
    control_hz: float = 30.0
    # networks
    d_model: int = 128
    num_heads: int = 4
    expert_layers: int = 4
    context_layers: int = 1
    mlp_ratio: int = 4
    image_grid: int = 2  # image tokens per camera = grid²
    cnn_channels: tuple[int, ...] = (16, 32, 64)
    tactile_channels_hidden: tuple[int, ...] = (16, 32)
    # physical-unit scales of the tactile normalisation log1p(x / scale), per channel
    tactile_scales: tuple[float, ...] = (1e-2, 1e-2, 1e-2, 1e-3, 1e-3)
    # The context slot (a name of ``CONTEXT_ENCODERS``): "scratch" (the defaults above) or "hf", a
    # pretrained vision-language model loaded from the local folder ``context_path`` (never downloaded;
    # the checkpoint stores the path, not the base weights; a relative path is inside the checkpoint,
    # a copy made by ``train --bundle-backbone``). Old configs lack both: scratch.
    context_encoder: str = "scratch"
    context_path: str | None = None
    context_lora_rank: int = 0  # hf: rank of LoRA adapters on the backbone's attention (0 = frozen as is)
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {sorted(MODES)}, got {self.mode!r}")
        for name in ("num_blocks", "block_size", "steps_per_block", "action_dim", "d_model"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        if self.window is not None and not 1 <= self.window <= self.num_blocks:
            raise ValueError(f"window must be in 1..K={self.num_blocks}, got {self.window}")
        if self.relative_actions and not self.last_action_input:
            raise ValueError("relative_actions needs last_action_input (the action they are relative to)")
        if self.progress_power <= 0:
            raise ValueError("progress_power must be > 0")
        if not 0 <= self.noise_scale <= 4:
            raise ValueError(f"noise_scale must be in [0, 4], got {self.noise_scale}")
        if not 0 <= self.continuity_actions <= self.horizon:
            raise ValueError(
                f"continuity_actions must be in 0..H={self.horizon}, got {self.continuity_actions}"
            )
        if self.d_model % self.num_heads:
            raise ValueError("d_model must be divisible by num_heads")
        if len(self.tactile_scales) != self.tactile_channels:
            raise ValueError("tactile_scales needs one scale per tactile channel")
        if self.context_lora_rank < 0:
            raise ValueError("context_lora_rank must be >= 0")
        if self.context_lora_rank and self.context_encoder != "hf":
            raise ValueError(
                'context_lora_rank needs context_encoder "hf" (adapters on a pretrained backbone)'
            )
        if self.context_encoder == "hf" and not self.context_path:
            raise ValueError('context_encoder "hf" needs context_path (a local model folder)')

    # derived sizes
    @property
    def horizon(self) -> int:
        return self.num_blocks * self.block_size

    @property
    def total_steps(self) -> int:
        return self.num_blocks * self.steps_per_block

    @property
    def state_dim(self) -> int:
        """Width of the state vector the context encoder reads: proprio, then (``last_action_input``)
        the last commanded action and its presence flag."""
        return self.proprio_dim + (self.action_dim + 1 if self.last_action_input else 0)

    @property
    def reads_last_action(self) -> bool:
        """Whether a chunk start uses the robot's last commanded action (input or continuity)."""
        return self.last_action_input or self.continuity_actions > 0

    @property
    def effective_window(self) -> int:
        return self.num_blocks if self.window is None else self.window

    @property
    def context_name(self) -> str:
        """What the handshake reports: "scratch", or "hf:FOLDER" (the base weights' folder name only)."""
        if self.context_path is None:
            return self.context_encoder
        return f"{self.context_encoder}:{Path(self.context_path).name}"

    @property
    def synchronous(self) -> bool:
        return MODES[self.mode][0]

    @property
    def tactile_source(self) -> str:
        return MODES[self.mode][1]

    @property
    def eata(self) -> bool:
        return MODES[self.mode][2]

    @property
    def uses_tactile(self) -> bool:
        return self.tactile_source != "none"

    def replace(self, **changes: Any) -> ModelConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown config keys: {sorted(unknown)}")
        tuples = {
            "cameras",
            "image_size",
            "tactile_size",
            "cnn_channels",
            "tactile_channels_hidden",
            "tactile_scales",
        }
        return cls(**{k: tuple(v) if k in tuples else v for k, v in data.items()})


def instruction_limit(instructions: Iterable[str], minimum: int = ModelConfig.max_instruction_bytes) -> int:
    """``max_instruction_bytes`` that holds every one of ``instructions`` whole (UTF-8 bytes), never
    below ``minimum`` (the default 64), so data whose instructions fit builds today's model."""
    return max([minimum, *(len(text.encode("utf-8")) for text in instructions)])


def tiny_config(**overrides: Any) -> ModelConfig:
    """A model small enough for unit tests (seconds on a CPU)."""
    base = ModelConfig(
        num_blocks=4,
        block_size=2,
        steps_per_block=2,
        action_dim=3,
        proprio_dim=4,
        cameras=("top",),
        image_size=(16, 16),
        num_fingertips=2,
        tactile_size=(4, 4),
        max_instruction_bytes=16,
        d_model=32,
        num_heads=2,
        expert_layers=1,
        context_layers=1,
        mlp_ratio=2,
        image_grid=1,
        cnn_channels=(8, 8),
        tactile_channels_hidden=(8,),
    )
    return base.replace(**overrides)
