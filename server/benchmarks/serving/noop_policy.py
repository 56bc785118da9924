"""A policy that does no model work: the serving path's own cost, with the real model's shapes.

It answers ``start_batch`` / ``step_batch`` at once with zero actions of the served shape and a
state that only counts steps, so a benchmark's round trip is the transport, the codec, the core and
the batcher, nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tacforcing.server.model import ModelConfig


@dataclass(frozen=True)
class NoopState:
    """Stands in for ``StreamState``: what the core stores between blocks."""

    blocks_done: int = 1

    def nbytes(self) -> int:
        return 0


class NoopPolicy:
    """The duck type of ``TacForcingPolicy`` that the serving core and batcher use."""

    def __init__(self, config: ModelConfig) -> None:
        self.config, self.model_id, self.device = config, f"noop-{config.mode}", "cpu"
        self._zeros = np.zeros((config.block_size, config.action_dim), np.float32)
        self._stacks: dict[int, np.ndarray] = {}  # batch size -> its (read-only) zero blocks

    def session_bytes(self) -> int:
        """What a session retains: the last block sent (the state holds nothing)."""
        return self._zeros.nbytes

    def _blocks(self, n: int) -> np.ndarray:
        if n not in self._stacks:
            self._stacks[n] = np.broadcast_to(self._zeros, (n, *self._zeros.shape))
        return self._stacks[n]

    def start_batch(
        self, observations: Sequence[object], tactiles: object, seeds: Sequence[int]
    ) -> tuple[list[NoopState], np.ndarray]:
        return [NoopState(1) for _ in observations], self._blocks(len(observations))

    def step_batch(self, states: Sequence[NoopState], tactiles: object) -> tuple[list[NoopState], np.ndarray]:
        return [NoopState(s.blocks_done + 1) for s in states], self._blocks(len(states))

    def unfinished_flow_times(self, state: NoopState, block_index: int) -> tuple[float, ...]:
        return tuple(0.0 for _ in range(block_index, self.config.num_blocks))
