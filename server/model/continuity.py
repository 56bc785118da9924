"""Chunk-start continuity (beyond the paper): a new chunk's first C actions are inpainted toward the
robot's last commanded action, with weight 1 at the first action falling linearly to 0 at action C.

Why: a position-servoed hand holds its target past contact, so joint positions cannot show the grip,
and a chunk's first block that guesses it wrong jumps — on a light can that is a crush before touch
can correct anything (in the ablation, 16–45 % of each arm's lift failures fall on a later chunk's first
block). Replacement inpainting for flow matching (x_λ = (1 − λ)·ε + λ·a): after every sampling step
that moves position i, x_i ← w_i·((1 − λ_i)·ε_i + λ_i·a_last) + (1 − w_i)·x_i, so the prefix follows
the straight path from its own noise to the last action and the rest of the chunk is denoised
around it. Sampling only (training ignores it); a session without a last action (an episode's
first chunk) gets weight 0, which leaves every number exactly as without continuity.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tacforcing.server.model.config import ModelConfig


@dataclass(frozen=True)
class Anchor:
    """What continuity needs between steps: ``target`` (b, d_a) the normalised last action,
    ``noise`` (b, C, d_a) the prefix's initial noise, ``weight`` (b, C) per position (0 rows: none)."""

    target: torch.Tensor
    noise: torch.Tensor
    weight: torch.Tensor

    def tensors(self) -> list[torch.Tensor]:
        return [self.target, self.noise, self.weight]

    @staticmethod
    def stack(anchors: list[Anchor]) -> Anchor:
        return Anchor(*(torch.cat(parts) for parts in zip(*(a.tensors() for a in anchors), strict=True)))

    def pick(self, i: int) -> Anchor:
        return Anchor(*(t[i : i + 1].clone() for t in self.tensors()))


def prefix_weights(config: ModelConfig) -> torch.Tensor:
    """(C,) float32: 1, 1 − 1/C, …, 1/C — the pull toward the last action per prefix position."""
    c = config.continuity_actions
    return 1.0 - torch.arange(c, dtype=torch.float32) / c


def make_anchor(
    config: ModelConfig, noise: torch.Tensor, targets: torch.Tensor, present: torch.Tensor
) -> Anchor:
    """The anchor of a chunk start: ``noise`` (b, H, d_a) its initial noise, ``targets`` (b, d_a) the
    normalised last actions (any finite value where absent), ``present`` (b,) bool."""
    c = config.continuity_actions
    weight = prefix_weights(config).to(noise.device).unsqueeze(0) * present.to(
        noise.device
    ).float().unsqueeze(1)
    return Anchor(targets.to(noise.device).float(), noise[:, :c].clone(), weight)


def pull(anchor: Anchor, actions: torch.Tensor, tau: torch.Tensor, moved: torch.Tensor) -> torch.Tensor:
    """``actions`` (b, H, d_a) after a step that reached flow times ``tau`` (b, H); only positions that
    ``moved`` (b, H) in it are pulled, so finished blocks keep their numbers."""
    c = anchor.weight.shape[1]
    lam = tau[:, :c].unsqueeze(-1)
    known = (1.0 - lam) * anchor.noise + lam * anchor.target.unsqueeze(1)
    w = (anchor.weight * moved[:, :c].float()).unsqueeze(-1)
    prefix = w * known + (1.0 - w) * actions[:, :c]
    return torch.cat([prefix, actions[:, c:]], dim=1)
