"""A pretrained Hugging Face vision-language model in the context slot (``context_encoder="hf"``).

Supported family: Idefics3 (``model_type`` "idefics3", e.g. SmolVLM-256M/500M-Instruct), loaded with
``AutoProcessor`` and ``AutoModel``; any other folder is refused in one line before it loads
(:mod:`tacforcing.server.model.backbone_folder` says why).

The prefix is the backbone's final hidden states, projected to the expert's width, plus one
proprio token. We chose this over the backbone's per-layer keys/values (π0-style joint attention)
because any backbone then plugs into the same expert (its width and depth need not match the
backbone's), the per-block cost does not grow with the backbone, and a session retains the expert's
per-layer K/V of those tokens, whose size grows with the expert's layers and width, not the
backbone's depth (``tacforcing bench model --vlm PATH`` measures both on the folder given). The
backbone is frozen and held outside the module tree:
it is moved with the module (``.to``) but is not in ``state_dict`` or ``parameters``, so our
checkpoint stores the folder's path and our own weights, never a copy of the base weights. Optional
LoRA adapters (``context_lora_rank``) on its attention query/value projections are ours: trained,
and saved in the checkpoint.

Nothing downloads: the folder must exist (``local_files_only``). Needs the ``[vlm]`` extra.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from tacforcing.server.model.backbone_folder import check_backbone_folder
from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.instructions import decode_instructions

INSTALL_HINT = "the hf context encoder needs transformers: pip install 'tacforcing[vlm]'"


def autocast_settings(device: torch.device) -> tuple[str, torch.dtype, bool]:
    """(device type, dtype, enabled) of the backbone's autocast: bf16 on CUDA, off elsewhere (the
    CPU path stays float32, bit-comparable with the offline reference)."""
    return device.type, torch.bfloat16, device.type == "cuda"


@contextlib.contextmanager
def backbone_autocast(device: torch.device) -> Iterator[None]:
    kind, dtype, enabled = autocast_settings(device)
    if not enabled:
        yield
        return
    with torch.autocast(kind, dtype=dtype):
        yield


def _transformers() -> Any:
    try:
        import transformers
    except ImportError as exc:  # an optional extra: say which
        raise ImportError(INSTALL_HINT) from exc
    # Its lines go to the process's handlers (one format, e.g. --log-format json), not its own;
    # its weight-loading bar is not a log line at all.
    transformers.logging.disable_default_handler()
    transformers.logging.enable_propagation()
    transformers.logging.disable_progress_bar()
    return transformers


def load_backbone(path: str | Path) -> tuple[nn.Module, Any]:
    """(model, processor) of a local folder written by ``save_pretrained``; never downloads."""
    folder = check_backbone_folder(path)  # a local folder of a supported family: nothing downloads
    tf = _transformers()
    level = tf.logging.get_verbosity()
    tf.logging.set_verbosity_error()  # the base model skips the LM head: say nothing about it
    try:
        processor = tf.AutoProcessor.from_pretrained(str(folder), local_files_only=True)
        model = tf.AutoModel.from_pretrained(str(folder), local_files_only=True)
    finally:
        tf.logging.set_verbosity(level)
    return model.eval().requires_grad_(False), processor


LORA_TARGETS = ("q_proj", "v_proj")  # attention query and value projections, as in the LoRA paper


class LoRA(nn.Module):
    """A low-rank update added to one frozen linear layer's output, (x·Aᵀ)·Bᵀ; B starts at zero, so a
    fresh adapter leaves the backbone exactly as it was."""

    def __init__(self, linear: nn.Linear, rank: int) -> None:
        super().__init__()
        self.down = nn.Parameter(torch.randn(rank, linear.in_features) / linear.in_features**0.5)
        self.up = nn.Parameter(torch.zeros(linear.out_features, rank))

    def hook(self, module: nn.Module, inputs: tuple[torch.Tensor, ...], output: torch.Tensor) -> torch.Tensor:
        return output + (inputs[0] @ self.down.t().to(inputs[0].dtype)) @ self.up.t().to(inputs[0].dtype)


def attach_lora(backbone: nn.Module, rank: int) -> nn.ModuleDict:
    """Adapters on every ``LORA_TARGETS`` linear layer, hooked into the backbone's forward."""
    adapters = nn.ModuleDict()
    for name, module in backbone.named_modules():
        if rank and isinstance(module, nn.Linear) and name.rsplit(".", 1)[-1] in LORA_TARGETS:
            adapter = LoRA(module, rank)
            adapters[name.replace(".", "__")] = adapter  # a module name may not contain dots
            module.register_forward_hook(adapter.hook)
    return adapters


def to_uint8_frames(images: torch.Tensor) -> np.ndarray:
    """(b, cams, 3, h, w) in [0, 1] → (b, cams, h, w, 3) uint8, the camera frames the robot sent."""
    frames = (images.detach() * 255.0).round().clamp(0, 255).to(torch.uint8)
    return frames.permute(0, 1, 3, 4, 2).cpu().numpy()


class HFContextEncoder(nn.Module):
    """Cameras + instruction through the backbone's own processor and model; proprio as one token."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        assert config.context_path is not None  # ModelConfig checks it
        self.path = config.context_path
        backbone, self.processor = load_backbone(self.path)
        object.__setattr__(self, "backbone", backbone)  # not a submodule: no state_dict, no params
        self.cameras = len(config.cameras)
        self.image_token = getattr(self.processor, "image_token", "<image>")
        tokenizer = getattr(self.processor, "tokenizer", self.processor)
        self.pad_id = int(tokenizer.pad_token_id or 0)
        width = backbone.config.get_text_config().hidden_size
        d = config.d_model
        self.proj = nn.Sequential(nn.LayerNorm(width), nn.Linear(width, d))
        self.proprio_proj = nn.Sequential(nn.Linear(config.state_dim, d), nn.SiLU(), nn.Linear(d, d))
        self.lora = attach_lora(backbone, config.context_lora_rank)
        # A fixed prefix length, so sessions stack into one batch: the prompt's image tokens plus one
        # token per instruction byte (no tokenizer makes more tokens than bytes); padded on the right.
        h, w = config.image_size
        blank = torch.zeros(1, self.cameras, 3, h, w)
        self.seq_len = self._processed(blank, [""])[0]["input_ids"].shape[1] + config.max_instruction_bytes
        self.num_tokens = self.seq_len + 1
        self.width = width

    # ------------------------------------------------------------------ moving the frozen backbone
    def _apply(self, fn: Callable[[torch.Tensor], torch.Tensor], recurse: bool = True) -> HFContextEncoder:
        self.backbone._apply(fn)  # .to(device) / .to(dtype) reach the backbone too
        return super()._apply(fn, recurse)

    @property
    def device(self) -> torch.device:
        return next(self.backbone.parameters()).device

    # ------------------------------------------------------------------ processor
    def _processed(self, images: torch.Tensor, texts: Sequence[str]) -> list[dict[str, torch.Tensor]]:
        frames = to_uint8_frames(images)
        out = []
        for cams, text in zip(frames, texts, strict=True):
            prompt = self.image_token * self.cameras + text
            out.append(dict(self.processor(text=[prompt], images=[list(cams)], return_tensors="pt")))
        return out

    def backbone_inputs(self, images: torch.Tensor, instruction: torch.Tensor) -> dict[str, torch.Tensor]:
        """The processor's tensors for a batch, text padded (right) or cut to ``seq_len``."""
        samples = self._processed(images, decode_instructions(instruction))
        batch: dict[str, torch.Tensor] = {}
        ids = torch.full((len(samples), self.seq_len), self.pad_id, dtype=torch.long)
        mask = torch.zeros((len(samples), self.seq_len), dtype=torch.long)
        for row, sample in enumerate(samples):
            n = min(self.seq_len, sample["input_ids"].shape[1])
            ids[row, :n], mask[row, :n] = sample["input_ids"][0, :n], sample["attention_mask"][0, :n]
        batch["input_ids"], batch["attention_mask"] = ids, mask
        for key in samples[0]:
            if key not in batch:
                batch[key] = torch.cat([s[key] for s in samples])
        return {k: v.to(self.device) for k, v in batch.items()}

    # ------------------------------------------------------------------ forward
    @property
    def tuned(self) -> bool:
        """Whether the backbone's output depends on our trained weights (LoRA adapters)."""
        return len(self.lora) > 0

    def features(self, images: torch.Tensor, instruction: torch.Tensor) -> torch.Tensor:
        """The backbone's (b, seq_len, width) float32 final hidden states, zero at padding.

        What a frozen-backbone run caches on disk (they do not depend on proprio or training); with
        LoRA adapters gradients flow to them, so nothing is cached."""
        inputs = self.backbone_inputs(images, instruction)
        grad = self.tuned and torch.is_grad_enabled()
        with torch.set_grad_enabled(grad), backbone_autocast(self.device):
            hidden = self.backbone(**inputs, use_cache=False).last_hidden_state
        return hidden.float() * inputs["attention_mask"].unsqueeze(-1)

    def from_features(self, features: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        """Cached or fresh backbone features + proprio → prefix tokens (b, seq_len + 1, d)."""
        return torch.cat([self.proj(features), self.proprio_proj(proprio).unsqueeze(1)], dim=1)

    def forward(self, images: torch.Tensor, proprio: torch.Tensor, instruction: torch.Tensor) -> torch.Tensor:
        return self.from_features(self.features(images, instruction).to(proprio.device), proprio)

    def backbone_parameters(self) -> int:
        return sum(p.numel() for p in self.backbone.parameters())
