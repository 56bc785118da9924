"""Shared builders for the model tests: a model of a tiny config and model-ready inputs."""

from __future__ import annotations

import torch

from tacforcing.server.model import ContextInputs, ModelConfig, TacForcingModel


def make_model(config: ModelConfig, seed: int = 0) -> TacForcingModel:
    torch.manual_seed(seed)
    return TacForcingModel(config).eval()


def make_inputs(
    config: ModelConfig, batch: int = 2, seed: int = 0
) -> tuple[ContextInputs, torch.Tensor, torch.Tensor]:
    """Context, tactile frames (b, K, M, C, h, w) in physical units, and initial noise (b, H, d_a)."""
    g = torch.Generator().manual_seed(seed)
    h, w = config.image_size
    ctx = ContextInputs(
        images=torch.rand(batch, len(config.cameras), 3, h, w, generator=g),
        proprio=torch.randn(batch, config.proprio_dim, generator=g),
        instruction=torch.randint(1, 257, (batch, config.max_instruction_bytes), generator=g),
    )
    frames = (
        torch.rand(
            batch,
            config.num_blocks,
            config.num_fingertips,
            config.tactile_channels,
            *config.tactile_size,
            generator=g,
        )
        * 2e-3
    )
    noise = torch.randn(batch, config.horizon, config.action_dim, generator=g)
    return ctx, frames, noise


def stream_chunk(
    model: TacForcingModel, ctx: ContextInputs, frames: torch.Tensor, noise: torch.Tensor
) -> torch.Tensor:
    """start + K−1 steps, pushing frame k−1 before block k; the whole chunk (b, H, d_a)."""
    state, block = model.start(ctx, frames[:, 0], noise)
    blocks = [block]
    for k in range(2, model.config.num_blocks + 1):
        state, block = model.step(state, frames[:, k - 1])
        blocks.append(block)
    return torch.cat(blocks, dim=1)
