"""Success of the scripted experts, reactive vs non-reactive: `python -m tacforcing.sim.expert_eval`."""

from __future__ import annotations

import argparse
import collections
import json

from tacforcing.sim import TASKS, make_env, make_expert


def evaluate(task: str, episodes: int, reactive: bool, seed: int = 0) -> dict[str, int]:
    """Outcome counts ("success" or the failure cause) over seeds seed .. seed+episodes-1."""
    env = make_env(task, render=False)
    expert = make_expert(task, env, reactive=reactive)
    counts: collections.Counter[str] = collections.Counter()
    for s in range(seed, seed + episodes):
        obs, info = env.reset(seed=s)
        expert.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            done = terminated or truncated
        counts["success" if info["success"] else info["failure"]] += 1
    env.close()
    return dict(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--task", default="all")
    args = parser.parse_args()
    for task in TASKS if args.task == "all" else [args.task]:
        for reactive in (True, False):
            counts = evaluate(task, args.episodes, reactive)
            rate = counts.get("success", 0) / args.episodes
            print(json.dumps({"task": task, "reactive": reactive, "success_rate": round(rate, 3), **counts}))


if __name__ == "__main__":
    main()
