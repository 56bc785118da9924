"""How well touch predicts the scripted experts' reactions: `python -m tacforcing.sim.touch_study`.

At every block boundary of reactive expert episodes the expert records the touch frame it reacted to
and its correction: the change of its next block of actions against the same plan without reacting
(`Expert.corrections`). Two regressors fitted on training seeds predict the correction from the 28 pad
summaries of `touch.feature_vector` (per pad: normal force, shear x/y, slip x/y, pressure centroid
x/y) on held-out seeds — ridge on the features and their pairwise products, and k-nearest
neighbours; R² = 1 − SSE/SST pooled over the action dimensions the expert changes, and the better
regressor's R² is what touch carries at least.
A policy can learn a reaction only as well as touch carries it: the goal is R² ≥ 0.8 per task.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.touch import feature_vector


def record(task: str, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """(features (n, 28), corrections (n, 16)) at every block boundary of the seeds' episodes."""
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
    x = np.array([feature_vector(touch) for touch, _ in expert.corrections])
    y = np.array([delta for _, delta in expert.corrections])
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


def ridge_predict(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, lam: float = 1e-3) -> np.ndarray:
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-9
    a, b = quadratic((x_train - mu) / sd), quadratic((x_test - mu) / sd)
    am, bm = a.mean(0), a.std(0) + 1e-9
    a, b = (a - am) / bm, (b - am) / bm
    w = np.linalg.solve(a.T @ a + lam * len(a) * np.eye(a.shape[1]), a.T @ (y_train - y_train.mean(0)))
    return b @ w + y_train.mean(0)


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
    return {
        "task": task,
        "r2": round(max(r2_ridge, r2_knn), 4),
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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="all", choices=["all", *TASKS])
    parser.add_argument("--train-episodes", type=int, default=200)
    parser.add_argument("--test-episodes", type=int, default=100)
    parser.add_argument("--seed0", type=int, default=800_000, help="training seeds start here, test seeds follow")
    parser.add_argument("--json", help="write the records here")
    args = parser.parse_args()
    train = range(args.seed0, args.seed0 + args.train_episodes)
    test = range(train.stop, train.stop + args.test_episodes)
    records = []
    for task in TASKS if args.task == "all" else [args.task]:
        records.append(study(task, train, test))
        print(json.dumps(records[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(records, f, indent=1)


if __name__ == "__main__":
    main()
