"""Can a policy without touch know what touch tells? `python -m tacforcing.sim.leak_probe`.

At every block boundary of episodes whose commands carry no hidden information (`--rollout`: the
touch-free nominal plan, what a policy that ignores touch executes; or `expert-replay`, the reactive
expert's commands of another seed replayed open loop, so the states are an expert's: the object
held, the grip rising at some moment, the world answering this episode's load), two probes fitted
on training seeds predict the task's decisive hidden state at that boundary (`Task.probe_targets`:
e.g. the mass poured in so far) on held-out seeds, from two feature sets:

- touch-free: the camera images of the last chunk start at the training resolution, and the
  proprioception at this boundary and the one before;
- touch: the 28 pad summaries (`touch.feature_vector`) at this boundary and the one before.

The probes are ridge regression (its strength chosen on a validation split) on the principal
components of the features, and a small MLP on the leading components; held-out R² per target. A
task leaks when the touch-free R² exceeds 0.2, over every boundary or over those where the
hidden state shows in the contacts (`Task.revealed`: the fill has begun, the peg presses on the
rim); touch carries the state when its R² over those boundaries reaches 0.8 (elsewhere nothing can
know it).
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from tacforcing.client.progress import Progress
from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.records import record_tasks
from tacforcing.sim.spec import BLOCK, CAMERAS, HORIZON
from tacforcing.sim.touch import feature_vector
from tacforcing.sim.touch_study import mlp_predict

RIDGE_STRENGTHS = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0)


def expert_commands(task: str, seed: int) -> list[np.ndarray]:
    """The reactive expert's executed commands over one episode (seed `seed`)."""
    env = make_env(task, render=False)
    expert = make_expert(task, env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    commands, done = [], False
    while not done:
        commands.append(expert.act(obs))
        obs, _, terminated, truncated, _ = env.step(commands[-1])
        done = terminated or truncated
    env.close()
    return commands


class Replay:
    """Open-loop commands, the last held once they run out: an expert's from another episode, so the
    states are an expert's (the object held, the grip rising) and the commands say nothing of this
    episode's hidden state."""

    def __init__(self, commands: list[np.ndarray]) -> None:
        self.commands, self.t = commands, 0

    def reset(self) -> None:
        self.t = 0

    def act(self, obs: dict) -> np.ndarray:
        self.t += 1
        return self.commands[min(self.t, len(self.commands)) - 1]


def actors(task: str, env: Any, seeds: range, rollout: str) -> list[Any]:
    """Who acts in each episode: the touch-free plan, or the expert's commands of the next seed."""
    if rollout == "touch-free":
        return [make_expert(task, env, reactive=False)] * len(seeds)
    partners = [seeds[(i + 1) % len(seeds)] for i in range(len(seeds))]
    return [Replay(expert_commands(task, s)) for s in partners]


def record(
    task: str, seeds: range, image_size: int, progress: Progress | None = None, rollout: str = "touch-free"
) -> dict[str, np.ndarray]:
    """Per block boundary: touch-free features, touch features, targets, and the episode's index.
    `rollout`: "touch-free" (the nominal plan) or "expert-replay" (an expert's commands replayed)."""
    env = make_env(task, render=False, image_size=image_size)
    rows: dict[str, list] = {"free": [], "touch": [], "target": [], "episode": [], "revealed": []}
    for i, (seed, actor) in enumerate(zip(seeds, actors(task, env, seeds, rollout), strict=True)):
        obs, _ = env.reset(seed=seed)
        actor.reset()
        images, prev, done, step = None, obs, False, 0
        while not done:
            if step % HORIZON == 0:
                frames = env.unwrapped.camera_frames()
                images = np.concatenate([frames[c].ravel() for c in CAMERAS]).astype(np.float32) / 255.0
            if step % BLOCK == 0 and step > 0:
                rows["free"].append(np.concatenate([images, obs["proprio"], prev["proprio"]]))
                rows["touch"].append(
                    np.concatenate([feature_vector(obs["tactile"]), feature_vector(prev["tactile"])])
                )
                rows["target"].append(list(env.unwrapped.task.probe_targets(step - 1).values()))
                rows["revealed"].append(env.unwrapped.task.revealed(step - 1))
                rows["episode"].append(i)
                prev = obs
            obs, _, terminated, truncated, _ = env.step(actor.act(obs))
            done, step = terminated or truncated, step + 1
        if progress is not None:
            progress.update(1, f"{task} seed {seed}")
    names = list(env.unwrapped.task.probe_targets(0))
    env.close()
    out = {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}
    out["revealed"] = out["revealed"].astype(bool)
    out["names"] = np.array(names)
    return out


def revealed_rows(rec: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The boundaries where the hidden state shows in the contacts (`Task.revealed`)."""
    keep = rec["revealed"]
    return {k: (v if k == "names" else v[keep]) for k, v in rec.items()}


def principal_components(train: np.ndarray, test: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Both sets projected on the training set's first k principal components (standardised first)."""
    mu, sd = train.mean(0), train.std(0) + 1e-6
    a, b = (train - mu) / sd, (test - mu) / sd
    _, sv, vt = np.linalg.svd(a, full_matrices=False)
    keep = min(k, int((sv > 1e-6 * sv[0]).sum()))  # constant pixels give empty directions
    basis = vt[:keep].T / sv[:keep] * np.sqrt(len(a))  # whitened: unit variance on the training set
    return a @ basis, b @ basis


def ridge_fit_predict(x: np.ndarray, y: np.ndarray, x_test: np.ndarray, lam: float) -> np.ndarray:
    mu, ym = x.mean(0), y.mean(0)
    a, b = x - mu, x_test - mu
    w = np.linalg.solve(a.T @ a + lam * len(a) * np.eye(a.shape[1]), a.T @ (y - ym))
    return b @ w + ym


def ridge_predict(x: np.ndarray, y: np.ndarray, x_test: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Ridge with its strength chosen on a validation split by episode (never by boundary)."""
    val = groups >= np.quantile(groups, 0.8)
    scores = [
        r2_per_target(y[val], ridge_fit_predict(x[~val], y[~val], x[val], lam)).mean()
        for lam in RIDGE_STRENGTHS
    ]
    return ridge_fit_predict(x, y, x_test, RIDGE_STRENGTHS[int(np.nanargmax(scores))])


def r2_per_target(y: np.ndarray, pred: np.ndarray) -> np.ndarray:
    sst = ((y - y.mean(0)) ** 2).sum(0)
    return np.where(sst > 0, 1.0 - ((y - pred) ** 2).sum(0) / np.maximum(sst, 1e-12), np.nan)


def probe(
    train: dict[str, np.ndarray], test: dict[str, np.ndarray], features: str
) -> dict[str, dict[str, float]]:
    """Held-out R² per target of the ridge and the MLP probes on one feature set."""
    y, y_test = train["target"], test["target"]
    pcs, pcs_test = principal_components(train[features], test[features], 256)
    ridge = r2_per_target(y_test, ridge_predict(pcs, y, pcs_test, train["episode"]))
    mlp = r2_per_target(y_test, mlp_predict(pcs[:, :64], y, pcs_test[:, :64]))
    names = [str(n) for n in train["names"]]
    return {
        n: {"ridge": round(float(r), 4), "mlp": round(float(m), 4)}
        for n, r, m in zip(names, ridge, mlp, strict=True)
    }


def study(
    task: str, train: range, test: range, image_size: int, progress: bool = True, rollout: str = "touch-free"
) -> dict[str, Any]:
    bar = Progress(len(train) + len(test), unit="episodes") if progress else None
    rec_train = record(task, train, image_size, bar, rollout)
    rec_test = record(task, test, image_size, bar, rollout)
    if bar is not None:
        bar.close()
    after_train, after_test = revealed_rows(rec_train), revealed_rows(rec_test)
    free, touch = probe(rec_train, rec_test, "free"), probe(after_train, after_test, "touch")
    free_after = probe(after_train, after_test, "free")
    best = {
        n: {"touch_free": max(*free[n].values(), *free_after[n].values()), "touch": max(touch[n].values())}
        for n in free
    }
    return {
        "task": task,
        "rollout": rollout,
        "image_size": image_size,
        "r2_best": best,
        "r2_touch_free": free,
        "r2_touch_free_revealed": free_after,
        "r2_touch": touch,
        "leaks": any(v["touch_free"] > 0.2 for v in best.values()),
        "touch_carries": all(v["touch"] >= 0.8 for v in best.values()),
        "boundaries_train": len(rec_train["target"]),
        "boundaries_test": len(rec_test["target"]),
        "boundaries_test_revealed": len(after_test["target"]),
        "train_seeds": [train.start, train.stop - 1],
        "test_seeds": [test.start, test.stop - 1],
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m tacforcing.sim.leak_probe",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", default="all", choices=["all", *TASKS])
    parser.add_argument("--train-episodes", type=int, default=150)
    parser.add_argument("--test-episodes", type=int, default=50)
    parser.add_argument(
        "--seed0", type=int, default=810_000, help="training seeds start here, test seeds follow"
    )
    parser.add_argument("--image-size", type=int, default=32, help="camera size (the training resolution)")
    parser.add_argument(
        "--rollout",
        choices=("touch-free", "expert-replay"),
        default="touch-free",
        help="whose episodes: the touch-free nominal plan, or the reactive expert's commands from the "
        "next seed replayed open loop (an expert's states, commands blind to this episode)",
    )
    parser.add_argument("--json", help="write the records here")
    args = parser.parse_args(argv)
    if args.train_episodes < 2 or args.test_episodes < 1 or args.image_size < 8:
        parser.error("--train-episodes >= 2, --test-episodes >= 1 and --image-size >= 8 are needed")
    train = range(args.seed0, args.seed0 + args.train_episodes)
    test = range(train.stop, train.stop + args.test_episodes)
    record_tasks(args.task, lambda t: study(t, train, test, args.image_size, rollout=args.rollout), args.json)


if __name__ == "__main__":
    main()
