"""Scripted experts with touch against the best touch-free plan: `python -m tacforcing.sim.expert_eval`.

For every task: the reactive expert on test seeds S, S+1, ...; the touch-free plans of the expert's
`touch_free_grid()` searched on tuning seeds (TUNE_SEED0 + i, never the test seeds), and the best of
them run on the same test seeds. Writes one record per task (fractions, episodes, failure causes).
"""

from __future__ import annotations

import argparse
import collections
import json
from typing import Any

from tacforcing.sim import TASKS, make_env, make_expert

TUNE_SEED0 = 700_000


def run_episodes(task: str, seeds: range, reactive: bool = True, plan: dict | None = None) -> dict[str, int]:
    """Outcome counts ("success" or the failure cause) over the given seeds."""
    env = make_env(task, render=False)
    expert = make_expert(task, env, reactive=reactive, plan=plan)
    counts: collections.Counter[str] = collections.Counter()
    for s in seeds:
        obs, info = env.reset(seed=s)
        expert.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            done = terminated or truncated
        counts["success" if info["success"] else (info["failure"] or "timeout")] += 1
    env.close()
    return dict(counts)


def best_touch_free(task: str, tune_episodes: int) -> tuple[dict, float]:
    """The touch-free plan with the highest success on the tuning seeds, and that success."""
    from tacforcing.sim.registry import expert_class

    seeds = range(TUNE_SEED0, TUNE_SEED0 + tune_episodes)
    scored = []
    for plan in expert_class(task).touch_free_grid():
        counts = run_episodes(task, seeds, reactive=False, plan=plan)
        scored.append((counts.get("success", 0) / tune_episodes, plan))
    rate, plan = max(scored, key=lambda x: x[0])
    return plan, rate


def task_record(task: str, episodes: int, seed0: int, tune_episodes: int) -> dict[str, Any]:
    seeds = range(seed0, seed0 + episodes)
    reactive = run_episodes(task, seeds)
    plan, tune_rate = best_touch_free(task, tune_episodes)
    touch_free = run_episodes(task, seeds, reactive=False, plan=plan)
    return {
        "task": task,
        "episodes": episodes,
        "test_seed0": seed0,
        "reactive": reactive.get("success", 0) / episodes,
        "best_touch_free": touch_free.get("success", 0) / episodes,
        "reactive_failures": {k: v for k, v in reactive.items() if k != "success"},
        "touch_free_failures": {k: v for k, v in touch_free.items() if k != "success"},
        "touch_free_plan": plan,
        "touch_free_tuning": {"seed0": TUNE_SEED0, "episodes": tune_episodes, "success": tune_rate},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100, help="test episodes per task")
    parser.add_argument("--seed0", type=int, default=900_000, help="first test seed")
    parser.add_argument("--tune-episodes", type=int, default=50, help="tuning episodes per touch-free plan")
    parser.add_argument("--task", default="all", choices=["all", *TASKS])
    parser.add_argument("--json", help="write the records here (a list, one per task)")
    args = parser.parse_args()
    records = []
    for task in TASKS if args.task == "all" else [args.task]:
        records.append(task_record(task, args.episodes, args.seed0, args.tune_episodes))
        print(json.dumps(records[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(records, f, indent=1)


if __name__ == "__main__":
    main()
