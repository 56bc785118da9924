"""The training objective of paper section 3.3 as pure functions (tested on hand-built tensors)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tacforcing.server.model import schedule
from tacforcing.server.model.config import ModelConfig


@dataclass
class TrainingTargets:
    noisy: torch.Tensor  # Ã_t: (b, H, d_a) interpolated block states
    steps: torch.Tensor  # n = p·N: (b,) float64 progress in sampling steps
    k_star: torch.Tensor  # ⌊Kp⌋ + 1: (b,) the block that sees touch
    active: torch.Tensor  # U(p) as a (b, H) float mask: started and unfinished positions
    velocity: torch.Tensor  # a − ε: (b, H, d_a)


def training_targets(
    config: ModelConfig, actions: torch.Tensor, noise: torch.Tensor, p: torch.Tensor
) -> TrainingTargets:
    """λ_k(p) = min(Kp / k, 1) (or the windowed/synchronous family), Ã = (1 − λ)ε + λA, k*, U(p)."""
    steps = p.double() * config.total_steps
    lam = schedule.positions_per_block(config, schedule.block_flow_times(config, steps)).float().unsqueeze(-1)
    active = schedule.positions_per_block(config, schedule.active_blocks(config, steps)).float()
    return TrainingTargets(
        noisy=(1 - lam) * noise + lam * actions,
        steps=steps,
        k_star=schedule.next_block(config, steps),
        active=active,
        velocity=actions - noise,
    )


def unfinished_position_loss(pred: torch.Tensor, target: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
    """Per sample: Σ_{i∈U} ||v̂_i − u_i||² / |U| (squared error summed over action dims); batch mean."""
    err = ((pred - target) ** 2).sum(-1) * active
    return (err.sum(1) / active.sum(1).clamp(min=1)).mean()
