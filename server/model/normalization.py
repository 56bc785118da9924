"""Normalisation statistics of proprio and actions, fitted on demonstrations, saved with a checkpoint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NormStats:
    """z-score statistics: x_norm = (x − mean) / std (std floored so constant dims stay finite).

    ``action_min``/``action_max``: the demonstrated range. Un-normalised actions are clipped to it, so
    a policy never asks the robot for more than the demonstrations did (a robot's safety layer
    rejects out-of-limit blocks outright). ±inf (no clipping) when unknown.
    """

    action_mean: np.ndarray
    action_std: np.ndarray
    proprio_mean: np.ndarray
    proprio_std: np.ndarray
    action_min: np.ndarray | None = None
    action_max: np.ndarray | None = None

    @staticmethod
    def identity(action_dim: int, proprio_dim: int) -> NormStats:
        return NormStats(
            np.zeros(action_dim, np.float32),
            np.ones(action_dim, np.float32),
            np.zeros(proprio_dim, np.float32),
            np.ones(proprio_dim, np.float32),
        )

    @staticmethod
    def fit(actions: np.ndarray, proprio: np.ndarray, min_std: float = 1e-3) -> NormStats:
        """From stacked (n, d_a) actions and (n, d_s) proprio samples."""

        def stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            x = np.asarray(x, np.float64).reshape(-1, x.shape[-1])
            return x.mean(0).astype(np.float32), np.maximum(x.std(0), min_std).astype(np.float32)

        flat = np.asarray(actions, np.float32).reshape(-1, actions.shape[-1])
        return NormStats(*stats(actions), *stats(proprio), action_min=flat.min(0), action_max=flat.max(0))

    def normalize_proprio(self, proprio: np.ndarray) -> np.ndarray:
        return ((proprio - self.proprio_mean) / self.proprio_std).astype(np.float32)

    def model_state(
        self, proprio: np.ndarray, last_action: np.ndarray | None, with_last_action: bool
    ) -> np.ndarray:
        """The state vector the context encoder reads (``ModelConfig.state_dim``): normalised proprio,
        then, for a model with ``last_action_input``, the last commanded action normalised like the
        actions and a flag 1 (zeros and flag 0 where there is none: an episode's first chunk)."""
        state = self.normalize_proprio(proprio)
        if not with_last_action:
            return state
        if last_action is None:
            extra = np.zeros(len(self.action_mean) + 1, np.float32)
        else:
            extra = np.append(self.normalize_actions(np.asarray(last_action, np.float32)), np.float32(1.0))
        return np.concatenate([state, extra]).astype(np.float32)

    def normalize_actions(self, actions: np.ndarray) -> np.ndarray:
        return ((actions - self.action_mean) / self.action_std).astype(np.float32)

    def unnormalize_actions(self, actions: np.ndarray) -> np.ndarray:
        out = actions * self.action_std + self.action_mean
        if self.action_min is not None and self.action_max is not None:
            out = np.clip(out, self.action_min, self.action_max)
        return out.astype(np.float32)

    def to_dict(self) -> dict[str, list[float]]:
        return {k: np.asarray(v).tolist() for k, v in self.__dict__.items() if v is not None}

    @staticmethod
    def from_dict(data: dict[str, list[float]]) -> NormStats:
        keys = ("action_mean", "action_std", "proprio_mean", "proprio_std", "action_min", "action_max")
        return NormStats(**{k: np.asarray(data[k], np.float32) for k in keys if k in data})
