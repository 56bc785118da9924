"""Block-wise flow schedule (paper eq. 4 and 5), generalised by a window w (beyond the paper).

Progress is measured in sampling steps n ∈ [0, N], N = K·S. Block k (1-based) is denoised over the
step interval [s_k·S, k·S] with s_k = max(0, k − w): λ_k(n) = clip((n − s_k S) / ((k − s_k) S), 0, 1).
With w = K, s_k = 0 and λ_k(n) = min(n / (kS), 1), exactly the paper. Synchronous experts (the
``base`` and ``fixed_tactile`` configurations) share one flow time λ(n) = n / N across the chunk.
"""

from __future__ import annotations

import torch

from tacforcing.server.model.config import ModelConfig


def _block_bounds(
    config: ModelConfig, device: torch.device | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Start and end step of every block's denoising interval, shape (K,) each."""
    k = torch.arange(1, config.num_blocks + 1, dtype=torch.float64, device=device)
    start = torch.clamp(k - config.effective_window, min=0.0)
    return start * config.steps_per_block, k * config.steps_per_block


def block_flow_times(config: ModelConfig, n: torch.Tensor) -> torch.Tensor:
    """λ_k(n) for every block: (...,) steps → (..., K) flow times in [0, 1] (float64)."""
    n = n.to(torch.float64).unsqueeze(-1)
    if config.synchronous:
        return (n / config.total_steps).clamp(0.0, 1.0).expand(*n.shape[:-1], config.num_blocks)
    start, end = _block_bounds(config, n.device)
    return ((n - start) / (end - start)).clamp(0.0, 1.0)


def active_blocks(config: ModelConfig, n: torch.Tensor) -> torch.Tensor:
    """Blocks the expert moves at progress n: started (n ≥ s_k S) and unfinished (λ < 1). (..., K) bool.

    These are the positions that carry the training loss; with w < K blocks that have not started
    are pure noise and carry none.
    """
    n = n.to(torch.float64).unsqueeze(-1)
    if config.synchronous:
        return (n < config.total_steps).expand(*n.shape[:-1], config.num_blocks)
    start, end = _block_bounds(config, n.device)
    return (n >= start) & (n < end)


def next_block(config: ModelConfig, n: torch.Tensor) -> torch.Tensor:
    """k*(n) = ⌊n / S⌋ + 1, the block scheduled to execute next (1-based, clamped to K). Long tensor."""
    k = torch.div(n.to(torch.float64), config.steps_per_block, rounding_mode="floor").long() + 1
    return k.clamp(max=config.num_blocks)


def schedule_table(config: ModelConfig) -> torch.Tensor:
    """λ_k(n) for n = 0…N as an (N + 1, K) table, for tests and visualisation."""
    return block_flow_times(config, torch.arange(config.total_steps + 1))


def positions_per_block(config: ModelConfig, per_block: torch.Tensor) -> torch.Tensor:
    """Expand a (..., K) per-block tensor to the H action positions (..., H), τ_i = λ_{b(i)}."""
    return per_block.repeat_interleave(config.block_size, dim=-1)
