"""The explicit streaming state of one or more sessions (batch dimension first everywhere)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch

from tacforcing.server.model.continuity import Anchor
from tacforcing.server.model.expert import KV


@dataclass(frozen=True)
class StreamState:
    """What a session keeps between blocks of a chunk.

    ``actions``: the partially denoised block states (b, H, d_a); ``steps``: sampling steps done
    per sample, n (b,); ``next_block``: 1-based index of the block the next ``step`` returns (b,);
    ``prefix_kv``: the context's per-layer keys/values, computed once per chunk; ``tactile_kv``:
    the latest touch's per-layer keys/values (None without touch). Immutable: a step returns a new
    state, so the previous one can answer a retried request.
    """

    actions: torch.Tensor
    steps: torch.Tensor
    next_block: torch.Tensor
    prefix_kv: list[KV]
    tactile_kv: list[KV] | None
    # relative actions: the action each sample's chunk is written against (b, d_a), robot units
    reference: torch.Tensor | None = None
    # chunk-start continuity (``ModelConfig.continuity_actions`` > 0): the prefix's pull
    anchor: Anchor | None = None

    @property
    def batch_size(self) -> int:
        return self.actions.shape[0]

    def replace(self, **changes: object) -> StreamState:
        return dataclasses.replace(self, **changes)

    def nbytes(self) -> int:
        """Bytes of retained tensors: what one session costs the server between blocks."""
        tensors = [self.actions, self.steps, self.next_block]
        tensors += [] if self.reference is None else [self.reference]
        tensors += [] if self.anchor is None else self.anchor.tensors()
        for kv in (self.prefix_kv, self.tactile_kv or []):
            for k, v in kv:
                tensors += [k, v]
        return sum(t.numel() * t.element_size() for t in tensors)

    @staticmethod
    def stack(states: list[StreamState]) -> StreamState:
        """Concatenate sessions along the batch dimension (for cross-session micro-batching)."""

        def cat_kv(kvs: list[list[KV]]) -> list[KV]:
            return [
                (torch.cat([s[i][0] for s in kvs]), torch.cat([s[i][1] for s in kvs]))
                for i in range(len(kvs[0]))
            ]

        touch = [s.tactile_kv for s in states]
        return StreamState(
            actions=torch.cat([s.actions for s in states]),
            steps=torch.cat([s.steps for s in states]),
            next_block=torch.cat([s.next_block for s in states]),
            prefix_kv=cat_kv([s.prefix_kv for s in states]),
            tactile_kv=None if touch[0] is None else cat_kv(touch),
            reference=None if states[0].reference is None else torch.cat([s.reference for s in states]),
            anchor=None if states[0].anchor is None else Anchor.stack([s.anchor for s in states]),
        )

    def split(self) -> list[StreamState]:
        """The inverse of ``stack``: one state per sample (copies, so no session pins the batch)."""

        def pick_kv(kv: list[KV] | None, i: int) -> list[KV] | None:
            return None if kv is None else [(k[i : i + 1].clone(), v[i : i + 1].clone()) for k, v in kv]

        return [
            StreamState(
                self.actions[i : i + 1].clone(),
                self.steps[i : i + 1].clone(),
                self.next_block[i : i + 1].clone(),
                pick_kv(self.prefix_kv, i),
                pick_kv(self.tactile_kv, i),
                None if self.reference is None else self.reference[i : i + 1].clone(),
                None if self.anchor is None else self.anchor.pick(i),
            )
            for i in range(self.batch_size)
        ]
