"""The Streaming Action Expert: a transformer over the H action tokens, one flow time per token.

Action tokens attend to three kinds of keys: the cached context prefix C_t, the M tactile tokens
Z^(k−1) (through the EATA additive mask) and the action tokens themselves. Context and tactile
tokens are not updated by the expert, so their per-layer keys/values can be computed once — per
chunk for the prefix, per push for touch — and reused by every sampling step (``cond_kv``).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.invariant import linear

KV = tuple[torch.Tensor, torch.Tensor]  # (b, heads, tokens, d_head) each


def time_embedding(tau: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal embedding of flow times in [0, 1]: (..., ) → (..., dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(1000.0) * torch.arange(half, device=tau.device, dtype=torch.float32) / half)
    angles = tau.float().unsqueeze(-1) * 1000.0 * freqs
    return torch.cat([angles.sin(), angles.cos()], dim=-1)


class ExpertLayer(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        d = config.d_model
        self.heads = config.num_heads
        self.batch_invariant = False  # inference only: see tacforcing.server.model.invariant
        self.norm_attn = nn.LayerNorm(d)
        self.norm_cond = nn.LayerNorm(d)
        self.qkv = nn.Linear(d, 3 * d)
        self.cond_proj = nn.Linear(d, 2 * d)
        self.out = nn.Linear(d, d)
        self.norm_mlp = nn.LayerNorm(d)
        self.mlp = nn.Sequential(
            nn.Linear(d, config.mlp_ratio * d), nn.GELU(), nn.Linear(config.mlp_ratio * d, d)
        )

    def _split(self, x: torch.Tensor) -> torch.Tensor:
        b, t, d = x.shape
        return x.view(b, t, self.heads, d // self.heads).transpose(1, 2)

    def cond_kv(self, tokens: torch.Tensor) -> KV:
        """Keys/values of condition tokens (prefix or touch) for this layer: cache them."""
        k, v = linear(self.cond_proj, self.norm_cond(tokens), self.batch_invariant).chunk(2, dim=-1)
        return self._split(k), self._split(v)

    def forward(self, x: torch.Tensor, cond: list[KV], mask: torch.Tensor) -> torch.Tensor:
        """x (b, H, d); cond: cached K/V in key order; mask (b, 1, H, keys) additive."""
        inv = self.batch_invariant
        q, k, v = (self._split(t) for t in linear(self.qkv, self.norm_attn(x), inv).chunk(3, dim=-1))
        keys = torch.cat([c[0] for c in cond] + [k], dim=2)
        values = torch.cat([c[1] for c in cond] + [v], dim=2)
        attn = F.scaled_dot_product_attention(q, keys, values, attn_mask=mask)
        x = x + linear(self.out, attn.transpose(1, 2).flatten(2), inv)
        up, act, down = self.mlp
        return x + linear(down, act(linear(up, self.norm_mlp(x), inv)), inv)


class StreamingActionExpert(nn.Module):
    """v_θ(Ã, τ, C, Z; M): velocity for every action position."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        d = config.d_model
        self.action_in = nn.Linear(config.action_dim, d)
        self.time_mlp = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.position = nn.Parameter(torch.randn(config.horizon, d) * 0.02)
        self.layers = nn.ModuleList(ExpertLayer(config) for _ in range(config.expert_layers))
        self.norm_out = nn.LayerNorm(d)
        self.action_out = nn.Linear(d, config.action_dim)
        self.d_model = d
        self.batch_invariant = False

    @property
    def batch_invariant(self) -> bool:
        return self._batch_invariant

    @batch_invariant.setter
    def batch_invariant(self, on: bool) -> None:
        self._batch_invariant = on
        for layer in self.layers:
            layer.batch_invariant = on

    def cond_kv(self, tokens: torch.Tensor) -> list[KV]:
        """Per-layer keys/values of condition tokens (b, n, d)."""
        return [layer.cond_kv(tokens) for layer in self.layers]

    def forward(
        self, actions: torch.Tensor, tau: torch.Tensor, cond: list[list[KV]], mask: torch.Tensor
    ) -> torch.Tensor:
        """actions (b, H, d_a) noisy states; tau (b, H) flow times; cond: per source, per layer K/V."""
        inv = self._batch_invariant
        up, act, down = self.time_mlp
        t = linear(down, act(linear(up, time_embedding(tau, self.d_model), inv)), inv)
        x = linear(self.action_in, actions, inv) + t + self.position
        for i, layer in enumerate(self.layers):
            x = layer(x, [source[i] for source in cond], mask)
        return linear(self.action_out, self.norm_out(x), inv)
