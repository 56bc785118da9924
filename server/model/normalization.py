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
    # relative actions (ModelConfig.relative_actions): z-score of a chunk's actions minus the last
    # commanded action before it (``fit_offsets``); None for absolute actions
    offset_mean: np.ndarray | None = None
    offset_std: np.ndarray | None = None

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

    @staticmethod
    def fit_offsets(
        episode_actions: list[np.ndarray], horizon: int, min_std: float = 1e-4
    ) -> tuple[np.ndarray, np.ndarray]:
        """(mean, std) of a[t + i] − a[t − 1] over every chunk start t (a[−1] = 0) and i < horizon,
        clamped at each episode's end as training chunks are."""
        total, total_sq, count = 0.0, 0.0, 0
        for actions in episode_actions:
            a = np.asarray(actions, np.float64)
            last = len(a) - 1
            before = np.vstack([np.zeros((1, a.shape[1])), a[:-1]])  # a[t - 1], zero at t = 0
            idx = np.minimum(np.arange(len(a))[:, None] + np.arange(horizon)[None, :], last)
            offsets = a[idx] - before[:, None, :]  # (T, H, d_a)
            total = total + offsets.sum((0, 1))
            total_sq = total_sq + (offsets**2).sum((0, 1))
            count += offsets.shape[0] * offsets.shape[1]
        mean = total / count
        std = np.sqrt(np.maximum(total_sq / count - mean**2, 0.0))
        return mean.astype(np.float32), np.maximum(std, min_std).astype(np.float32)

    @property
    def relative(self) -> bool:
        return self.offset_mean is not None

    def reference(self, last_action: np.ndarray | None) -> np.ndarray:
        """What a relative chunk is written against: the last commanded action, zero where none."""
        if last_action is None:
            return np.zeros(len(self.action_mean), np.float32)
        return np.asarray(last_action, np.float32)

    def normalize_chunk(self, actions: np.ndarray, last_action: np.ndarray | None) -> np.ndarray:
        """A chunk's actions as the expert writes them: absolute z-scores, or (relative) z-scored
        offsets from ``last_action``."""
        if not self.relative:
            return self.normalize_actions(actions)
        return ((actions - self.reference(last_action) - self.offset_mean) / self.offset_std).astype(
            np.float32
        )

    def unnormalize_chunk(self, actions: np.ndarray, references: np.ndarray | None) -> np.ndarray:
        """Robot units of (b, n, d_a) model outputs; ``references`` (b, d_a): each sample's
        ``reference`` (relative actions only). Clipped to the demonstrated range, as absolute ones."""
        if not self.relative:
            return self.unnormalize_actions(actions)
        if references is None:
            raise ValueError("relative actions need each sample's reference action")
        return self._within_range(
            actions * self.offset_std + self.offset_mean + np.asarray(references)[:, None, :]
        )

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
        return self._within_range(actions * self.action_std + self.action_mean)

    def _within_range(self, actions: np.ndarray) -> np.ndarray:
        """Clipped to the demonstrated range (when known), float32."""
        if self.action_min is not None and self.action_max is not None:
            actions = np.clip(actions, self.action_min, self.action_max)
        return actions.astype(np.float32)

    def to_dict(self) -> dict[str, list[float]]:
        return {k: np.asarray(v).tolist() for k, v in self.__dict__.items() if v is not None}

    @staticmethod
    def from_dict(data: dict[str, list[float]]) -> NormStats:
        keys = ("action_mean", "action_std", "proprio_mean", "proprio_std", "action_min", "action_max")
        keys += ("offset_mean", "offset_std")
        return NormStats(**{k: np.asarray(data[k], np.float32) for k in keys if k in data})
