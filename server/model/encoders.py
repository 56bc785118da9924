"""Encoders: the task context (the "VLM" slot) and the shared fingertip tactile encoder f_tac."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch import nn

from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.invariant import linear


def _conv_stack(in_channels: int, channels: Sequence[int], norm: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for out_channels in channels:
        layers.append(nn.Conv2d(in_channels, out_channels, 3, stride=2, padding=1))
        if norm:
            layers.append(nn.GroupNorm(min(8, out_channels), out_channels))
        layers.append(nn.SiLU())
        in_channels = out_channels
    return nn.Sequential(*layers)


class ScratchContextEncoder(nn.Module):
    """Cameras + proprio + instruction → prefix tokens C_t, small enough to train on a CPU.

    Tokens: grid² per camera (a strided CNN, average-pooled to a grid), one proprio token, one
    instruction token (position-aware byte embeddings, mean over the real bytes), then a few
    transformer layers mixing them. A pretrained backbone plugs in through ``CONTEXT_ENCODERS``.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        d, grid = config.d_model, config.image_grid
        self.cnn = _conv_stack(3, config.cnn_channels)
        self.pool = nn.AdaptiveAvgPool2d(grid)
        self.image_proj = nn.Linear(config.cnn_channels[-1], d)
        self.camera_embed = nn.Parameter(torch.zeros(len(config.cameras), 1, d))
        self.grid_embed = nn.Parameter(torch.randn(1, grid * grid, d) * 0.02)
        self.proprio_proj = nn.Sequential(nn.Linear(config.state_dim, d), nn.SiLU(), nn.Linear(d, d))
        self.byte_embed = nn.Embedding(257, d, padding_idx=0)
        self.byte_pos = nn.Parameter(torch.randn(config.max_instruction_bytes, d) * 0.02)
        layer = nn.TransformerEncoderLayer(
            d, config.num_heads, config.mlp_ratio * d, dropout=0.0, batch_first=True, norm_first=True
        )
        self.mixer = nn.TransformerEncoder(layer, config.context_layers, enable_nested_tensor=False)
        self.num_tokens = len(config.cameras) * grid * grid + 2

    def forward(self, images: torch.Tensor, proprio: torch.Tensor, instruction: torch.Tensor) -> torch.Tensor:
        """images (b, cams, 3, h, w) in [0, 1]; proprio (b, d_s) normalised; instruction (b, L) bytes."""
        b, cams = images.shape[:2]
        feats = self.pool(self.cnn(images.flatten(0, 1) * 2.0 - 1.0))  # (b·cams, c, g, g)
        feats = self.image_proj(feats.flatten(2).transpose(1, 2))  # (b·cams, g², d)
        feats = feats.view(b, cams, -1, feats.shape[-1]) + self.camera_embed + self.grid_embed
        valid = (instruction > 0).unsqueeze(-1).float()
        words = (self.byte_embed(instruction) + self.byte_pos) * valid
        text = words.sum(1, keepdim=True) / valid.sum(1, keepdim=True).clamp(min=1.0)
        tokens = torch.cat([feats.flatten(1, 2), self.proprio_proj(proprio).unsqueeze(1), text], dim=1)
        return self.mixer(tokens)


def _hf_context_encoder(config: ModelConfig) -> nn.Module:
    from tacforcing.server.model.hf_context import HFContextEncoder  # transformers loads only here

    return HFContextEncoder(config)


# name (``config.context_encoder``) → factory(config). A pretrained VLM loads its weights from the
# local folder ``config.context_path``; nothing is ever downloaded.
CONTEXT_ENCODERS: dict[str, Callable[[ModelConfig], nn.Module]] = {
    "scratch": ScratchContextEncoder,
    "hf": _hf_context_encoder,
}


def build_context_encoder(config: ModelConfig) -> nn.Module:
    name = config.context_encoder
    if name not in CONTEXT_ENCODERS:
        raise ValueError(f"unknown context encoder {name!r}; registered: {sorted(CONTEXT_ENCODERS)}")
    return CONTEXT_ENCODERS[name](config)


def normalise_tactile(maps: torch.Tensor, scales: Sequence[float]) -> torch.Tensor:
    """Physical units → sign(x)·log1p(|x| / scale) per channel (the simulator: force in 10 mN, slip in mm/s)."""
    scale = torch.tensor(scales, dtype=maps.dtype, device=maps.device).view(-1, 1, 1)
    return torch.sign(maps) * torch.log1p(maps.abs() / scale)


class TactileEncoder(nn.Module):
    """f_tac: (b, M, C, h, w) deformation maps in physical units → (b, M, d) tokens.

    One CNN shared by all fingertips, plus a learned fingertip-identity embedding.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.scales = tuple(config.tactile_scales)
        # no normalisation layers: a per-sample norm would erase the contact magnitude, the signal itself
        self.cnn = _conv_stack(config.tactile_channels, config.tactile_channels_hidden, norm=False)
        hidden = config.tactile_channels_hidden[-1]
        self.proj = nn.Sequential(
            nn.Linear(2 * hidden, config.d_model), nn.SiLU(), nn.Linear(config.d_model, config.d_model)
        )
        self.finger_embed = nn.Parameter(torch.randn(config.num_fingertips, config.d_model) * 0.02)
        # Inference only (tacforcing.server.model.invariant): the projection as one GEMM per sample.
        # The convolutions stay batched: per-sample results do not depend on the batch on CPU (held
        # by tests/model/test_batch_invariance.py).
        self.batch_invariant = False

    def forward(self, maps: torch.Tensor) -> torch.Tensor:
        b, m = maps.shape[:2]
        feats = self.cnn(normalise_tactile(maps.flatten(0, 1), self.scales))
        pooled = torch.cat([feats.mean(dim=(2, 3)), feats.amax(dim=(2, 3))], dim=-1)  # mean + peak contact
        if not self.batch_invariant:
            return self.proj(pooled).view(b, m, -1) + self.finger_embed
        up, act, down = self.proj
        tokens = linear(down, act(linear(up, pooled.view(b, m, -1), True)), True)
        return tokens + self.finger_embed
