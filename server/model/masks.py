"""Attention masks of the expert: EATA (paper eq. 6) and the optional strict isolation."""

from __future__ import annotations

import torch

from tacforcing.server.model.config import ModelConfig


def block_of_position(config: ModelConfig, device: torch.device | None = None) -> torch.Tensor:
    """b(i) for i = 1…H as a (H,) long tensor of 1-based block indices."""
    return torch.arange(config.horizon, device=device) // config.block_size + 1


def expert_mask(config: ModelConfig, k_star: torch.Tensor, prefix_len: int) -> torch.Tensor:
    """Additive mask (b, 1, H, prefix + M + H) for queries = action tokens.

    Keys are ordered [prefix, tactile, actions]; without touch (``base``) there are no tactile keys.
    The prefix is always visible. Touch: EATA shows it only to block k*; ``no_eata`` and
    ``fixed_tactile`` to every block. Strict isolation also hides block k*'s tokens from the
    other blocks, so far blocks cannot read touch through block k*'s hidden states in deeper layers.
    """
    b, h = k_star.shape[0], config.horizon
    blocks = block_of_position(config, k_star.device)
    in_next = blocks.unsqueeze(0) == k_star.unsqueeze(1)  # (b, H): position belongs to block k*
    visible = [torch.ones(b, h, prefix_len, dtype=torch.bool, device=k_star.device)]
    if config.uses_tactile:
        sees_touch = in_next if config.eata else torch.ones_like(in_next)
        visible.append(sees_touch.unsqueeze(-1).expand(b, h, config.num_fingertips))
    action_vis = torch.ones(b, h, h, dtype=torch.bool, device=k_star.device)
    if config.eata and config.strict_isolation:
        # query outside k* may not look at keys inside k*
        action_vis = ~((~in_next).unsqueeze(-1) & in_next.unsqueeze(1))
    visible.append(action_vis)
    mask = torch.zeros(
        b, h, prefix_len + (config.num_fingertips if config.uses_tactile else 0) + h, device=k_star.device
    )
    mask.masked_fill_(~torch.cat(visible, dim=-1), float("-inf"))
    return mask.unsqueeze(1)
