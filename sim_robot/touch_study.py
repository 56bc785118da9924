"""How well touch predicts the scripted experts' reactions: `python -m tacforcing.sim.touch_study`.

At every block boundary of reactive expert episodes the expert records the touch frame it reacted to
and its correction: the change of its next block of actions against the same plan without reacting
(`Expert.corrections`). Two regressors fitted on training seeds predict the correction from the 28 pad
summaries of `touch.feature_vector` (per pad: normal force, shear x/y, slip x/y, pressure centroid
x/y), plus what a policy also knows there — the proprioception and the boundary's step in the
episode (touch alone cannot say that an expert does not react before its stroke starts) — on
held-out seeds — a small MLP, ridge on the features and their pairwise products, and
k-nearest neighbours; R² = 1 − SSE/SST pooled over the action dimensions the expert changes, and the better
regressor's R² is what touch carries at least.
A policy can learn a reaction only as well as touch carries it: the goal is R² ≥ 0.8 per task.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.records import record_tasks
from tacforcing.sim.touch import feature_vector


def record(task: str, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """(features (n, 61), corrections (n, 16)) at every block boundary of the seeds' episodes."""
    env = make_env(task, render=False)
    expert = make_expert(task, env)
    expert.corrections = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        expert.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(expert.act(obs))
            done = terminated or truncated
    env.close()
    x = np.array(
        [
            np.concatenate([feature_vector(touch), proprio, [step]])
            for step, touch, proprio, _ in expert.corrections
        ]
    )
    y = np.array([delta for *_, delta in expert.corrections])
    return x, y


def knn_predict(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, k: int = 5) -> np.ndarray:
    """Distance-weighted k-nearest-neighbour regression on standardised features."""
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-9
    a, b = (x_train - mu) / sd, (x_test - mu) / sd
    d2 = (b**2).sum(1)[:, None] + (a**2).sum(1)[None, :] - 2 * b @ a.T
    idx = np.argsort(d2, axis=1)[:, :k]
    w = 1.0 / (np.sqrt(np.maximum(np.take_along_axis(d2, idx, 1), 0)) + 1e-6)
    return (y_train[idx] * w[:, :, None]).sum(1) / w.sum(1, keepdims=True)


def quadratic(x: np.ndarray) -> np.ndarray:
    """The features, their squares and pairwise products (the interactions a threshold × force needs)."""
    i, j = np.triu_indices(x.shape[1])
    return np.concatenate([x, x[:, i] * x[:, j]], axis=1)


def ridge_predict(
    x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, lam: float = 1e-3
) -> np.ndarray:
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-9
    a, b = quadratic((x_train - mu) / sd), quadratic((x_test - mu) / sd)
    am, bm = a.mean(0), a.std(0) + 1e-9
    a, b = (a - am) / bm, (b - am) / bm
    w = np.linalg.solve(a.T @ a + lam * len(a) * np.eye(a.shape[1]), a.T @ (y_train - y_train.mean(0)))
    return b @ w + y_train.mean(0)


def mlp_predict(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_test: np.ndarray,
    epochs: int = 400,
    hidden: int = 64,
    seed: int = 0,
) -> np.ndarray:
    """A two-hidden-layer tanh MLP trained with full-batch Adam on standardised inputs and outputs."""
    rng = np.random.default_rng(seed)
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-9
    ym, ys = y_train.mean(0), y_train.std(0)
    ys = np.where(ys > 0, ys, 1.0)
    a, target = (x_train - mu) / sd, (y_train - ym) / ys
    sizes = [a.shape[1], hidden, hidden, y_train.shape[1]]
    params = [
        p
        for i, o in zip(sizes, sizes[1:], strict=False)
        for p in (rng.normal(0, i**-0.5, (i, o)), np.zeros(o))
    ]
    moments = [[np.zeros_like(p), np.zeros_like(p)] for p in params]
    for step in range(1, epochs + 1):
        grads = _mlp_grads(params, a, target)
        for p, g, m in zip(params, grads, moments, strict=True):
            m[0] = 0.9 * m[0] + 0.1 * g
            m[1] = 0.999 * m[1] + 0.001 * g * g
            p -= 3e-3 * (m[0] / (1 - 0.9**step)) / (np.sqrt(m[1] / (1 - 0.999**step)) + 1e-8)
    return _mlp_forward(params, (x_test - mu) / sd)[-1] * ys + ym


def _mlp_forward(params: list[np.ndarray], x: np.ndarray) -> list[np.ndarray]:
    w1, b1, w2, b2, w3, b3 = params
    h1 = np.tanh(x @ w1 + b1)
    h2 = np.tanh(h1 @ w2 + b2)
    return [x, h1, h2, h2 @ w3 + b3]


def _mlp_grads(params: list[np.ndarray], x: np.ndarray, target: np.ndarray) -> list[np.ndarray]:
    w1, _, w2, _, w3, _ = params
    x, h1, h2, out = _mlp_forward(params, x)
    d3 = 2 * (out - target) / len(x)
    d2 = (d3 @ w3.T) * (1 - h2**2)
    d1 = (d2 @ w2.T) * (1 - h1**2)
    return [x.T @ d1, d1.sum(0), h1.T @ d2, d2.sum(0), h2.T @ d3, d3.sum(0)]


def r_squared(y: np.ndarray, pred: np.ndarray, dims: np.ndarray) -> float:
    sse = ((y[:, dims] - pred[:, dims]) ** 2).sum()
    sst = ((y[:, dims] - y[:, dims].mean(0)) ** 2).sum()
    return float(1.0 - sse / sst) if sst > 0 else float("nan")


def study(task: str, train: range, test: range) -> dict[str, Any]:
    x_tr, y_tr = record(task, train)
    x_te, y_te = record(task, test)
    dims = np.flatnonzero(np.abs(y_tr).max(0) > 1e-9)  # the action dimensions this expert corrects
    reacted = np.abs(y_te[:, dims]).max(1) > 1e-9
    r2_ridge = r_squared(y_te, ridge_predict(x_tr, y_tr, x_te), dims)
    r2_knn = r_squared(y_te, knn_predict(x_tr, y_tr, x_te), dims)
    r2_mlp = r_squared(y_te[:, dims], mlp_predict(x_tr, y_tr[:, dims], x_te), np.arange(len(dims)))
    return {
        "task": task,
        "r2": round(max(r2_ridge, r2_knn, r2_mlp), 4),
        "r2_mlp": round(r2_mlp, 4),
        "r2_ridge_quadratic": round(r2_ridge, 4),
        "r2_knn": round(r2_knn, 4),
        "boundaries_train": len(y_tr),
        "boundaries_test": len(y_te),
        "reactions_test": int(reacted.sum()),
        "corrected_dims": [int(d) for d in dims],
        "train_seeds": [train.start, train.stop - 1],
        "test_seeds": [test.start, test.stop - 1],
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="all", choices=["all", *TASKS])
    parser.add_argument("--train-episodes", type=int, default=200)
    parser.add_argument("--test-episodes", type=int, default=100)
    parser.add_argument(
        "--seed0", type=int, default=800_000, help="training seeds start here, test seeds follow"
    )
    parser.add_argument("--json", help="write the records here")
    args = parser.parse_args()
    train = range(args.seed0, args.seed0 + args.train_episodes)
    test = range(train.stop, train.stop + args.test_episodes)
    record_tasks(args.task, lambda t: study(t, train, test), args.json)


if __name__ == "__main__":
    main()
