"""Feature statistics in LeRobot's form: per episode (columns ``stats/<feature>/<stat>`` of the
episodes table) and over the dataset (``meta/stats.json``): min, max, mean, std, count and the
quantiles q01, q10, q50, q90, q99 (pi0.5 normalises by q01 / q99).

As LeRobot computes them: numeric features over the frame axis (a (5, 16, 16) map has (5, 16, 16)
statistics); camera images per channel in [0, 1], shape (3, 1, 1). Over several episodes a quantile
is the frame-count-weighted mean of the episodes' quantiles, as LeRobot's ``aggregate_stats`` does
(exact for one episode, an approximation over many); a row recorded before quantiles were written
leaves them out of the total.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tacforcing.sim import lerobot_format as fmt
from tacforcing.sim.spec import CAMERAS, FINGERTIPS, SPEC

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}  # LeRobot's names
STATS = ("min", "max", "mean", "std", "count", *QUANTILES)


def _stats(x: np.ndarray, axis: tuple[int, ...], keepdims: bool) -> dict[str, np.ndarray]:
    x = x.astype(np.float64)
    quantiles = np.quantile(x, list(QUANTILES.values()), axis=axis, keepdims=keepdims)
    return {
        "min": x.min(axis=axis, keepdims=keepdims),
        "max": x.max(axis=axis, keepdims=keepdims),
        "mean": x.mean(axis=axis, keepdims=keepdims),
        "std": x.std(axis=axis, keepdims=keepdims),
        "count": np.array([x.shape[0]]),
        **dict(zip(QUANTILES, quantiles, strict=True)),
    }


def _squeeze_frames(s: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: (v if k == "count" else v[0]) for k, v in s.items()}


def episode_stats(
    arrays: dict[str, np.ndarray], episode_index: int, first_index: int, task_index: int
) -> dict[str, dict[str, np.ndarray]]:
    """Statistics of one episode's features (the arrays of ``collect.record_episode``)."""
    n = len(arrays["actions"])
    out = {}
    for i, cam in enumerate(CAMERAS):  # (T, h, w, 3) -> channel-first (3, 1, 1), in [0, 1]
        chw = np.moveaxis(arrays["images"][:, i], -1, 1) / 255.0
        out[fmt.camera_key(cam)] = _squeeze_frames(_stats(chw, (0, 2, 3), keepdims=True))
    out[fmt.STATE] = _stats(arrays["proprio"], (0,), keepdims=False)
    out[fmt.ACTION] = _stats(arrays["actions"], (0,), keepdims=False)
    for i, tip in enumerate(FINGERTIPS):
        out[fmt.tactile_key(tip)] = _stats(arrays["tactile"][:, i], (0,), keepdims=False)
    frame = np.arange(n)
    index = {
        "timestamp": frame / SPEC.control_hz,
        "frame_index": frame,
        "episode_index": np.full(n, episode_index),
        "index": first_index + frame,
        "task_index": np.full(n, task_index),
    }
    out.update({k: _stats(v[:, None], (0,), keepdims=False) for k, v in index.items()})
    return out


def flat_stats(stats: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    return {f"stats/{key}/{name}": value.tolist() for key, s in stats.items() for name, value in s.items()}


def from_row(row: dict[str, Any]) -> dict[str, dict[str, np.ndarray]]:
    """The statistics of one episodes-table row (the inverse of :func:`flat_stats`)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for column, value in row.items():
        if column.startswith("stats/"):
            _, key, name = column.split("/")
            out.setdefault(key, {})[name] = np.asarray(value, np.float64)
    return out


def combine(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One feature's statistics over the frames of both (count-weighted mean, pooled variance)."""
    na, nb = float(a["count"][0]), float(b["count"][0])
    wa, wb = na / (na + nb), nb / (na + nb)
    mean = wa * a["mean"] + wb * b["mean"]
    var = wa * (a["std"] ** 2 + (a["mean"] - mean) ** 2) + wb * (b["std"] ** 2 + (b["mean"] - mean) ** 2)
    quantiles = {q: wa * a[q] + wb * b[q] for q in QUANTILES if q in a and q in b}
    return {
        "min": np.minimum(a["min"], b["min"]),
        "max": np.maximum(a["max"], b["max"]),
        "mean": mean,
        "std": np.sqrt(var),
        "count": np.array([int(na + nb)]),
        **quantiles,
    }


def merge(total: dict[str, dict[str, np.ndarray]], episode: dict[str, dict[str, np.ndarray]]) -> dict:
    return {k: combine(total[k], v) if k in total else v for k, v in episode.items()}


def to_json(stats: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, Any]]:
    return {k: {name: np.asarray(v).tolist() for name, v in s.items()} for k, s in sorted(stats.items())}
