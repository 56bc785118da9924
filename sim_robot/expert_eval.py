"""Scripted experts with touch against the best touch-free plan: `python -m tacforcing.sim.expert_eval`.

For every task: the reactive expert on test seeds S, S+1, ...; the touch-free plans of the expert's
`touch_free_grid()` searched on tuning seeds (TUNE_SEED0 + i, never the test seeds), and the best of
them run on the same test seeds. Writes one record per task (fractions, episodes, failure causes).

It is also the information-latency oracle and the precision envelope every learned arm is read
against: `--touch-refresh R` lets the reactive expert read touch only every R control steps (`step`,
`block`, `chunk`, `never` or a number) and react only then; `--grip-noise-mm` / `--arm-noise-mm` add
zero-mean i.i.d. noise to the commands executed every step (the expert's own labels untouched).
"""

from __future__ import annotations

import argparse
import collections
from typing import Any

import numpy as np

from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.dart import ExecutionNoise
from tacforcing.sim.records import record_tasks
from tacforcing.sim.spec import BLOCK, HORIZON

TUNE_SEED0 = 700_000
NO_NOISE = ExecutionNoise()
REFRESH_NAMES = {"step": 1, "block": BLOCK, "chunk": HORIZON, "never": None}


def touch_period(refresh: str) -> int | None:
    """Control steps between touch readings for a `--touch-refresh` value (None: never)."""
    if refresh in REFRESH_NAMES:
        return REFRESH_NAMES[refresh]
    try:
        steps = int(refresh)
    except ValueError:
        steps = 0
    if steps < 1:
        raise argparse.ArgumentTypeError(
            f"--touch-refresh takes {', '.join(REFRESH_NAMES)} or a positive number of control steps, "
            f"got {refresh!r}"
        )
    return steps


def millimetres(text: str) -> float:
    """A noise level for argparse: a finite number of millimetres >= 0."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not np.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"expected millimetres >= 0, got {text!r}")
    return value


def run_episodes(
    task: str,
    seeds: range,
    reactive: bool = True,
    plan: dict | None = None,
    period: int | None = BLOCK,
    noise: ExecutionNoise = NO_NOISE,
) -> tuple[dict[str, int], list[int | None]]:
    """Outcome counts ("success" or the failure cause) over the given seeds, and each episode's
    first reaction step (None where the expert never changed its plan)."""
    env = make_env(task, render=False)
    expert = make_expert(task, env, reactive=reactive, plan=plan, touch_period=period)
    counts: collections.Counter[str] = collections.Counter()
    first_reactions: list[int | None] = []
    for s in seeds:
        obs, info = env.reset(seed=s)
        expert.reset()
        rng, done = noise.generator(s), False
        while not done:
            obs, _, terminated, truncated, info = env.step(noise.apply(expert.act(obs), rng))
            done = terminated or truncated
        counts["success" if info["success"] else (info["failure"] or "timeout")] += 1
        first_reactions.append(expert.reaction_steps[0] if expert.reaction_steps else None)
    env.close()
    return dict(counts), first_reactions


def best_touch_free(task: str, tune_episodes: int) -> tuple[dict, float]:
    """The touch-free plan with the highest success on the tuning seeds (noise-free), and that success."""
    from tacforcing.sim.registry import expert_class

    seeds = range(TUNE_SEED0, TUNE_SEED0 + tune_episodes)
    scored = []
    for plan in expert_class(task).touch_free_grid():
        counts, _ = run_episodes(task, seeds, reactive=False, plan=plan)
        scored.append((counts.get("success", 0) / tune_episodes, plan))
    rate, plan = max(scored, key=lambda x: x[0])
    return plan, rate


def reaction_summary(first: list[int | None]) -> dict[str, Any]:
    """The distribution of the expert's first reaction step over the episodes."""
    steps = np.array([s for s in first if s is not None])
    summary: dict[str, Any] = {"episodes_without": len(first) - len(steps)}
    if len(steps):
        q = np.percentile(steps, [0, 10, 50, 90, 100])
        summary.update(dict(zip(("min", "p10", "median", "p90", "max"), (float(x) for x in q), strict=True)))
        summary["by_chunk"] = np.bincount(steps // HORIZON).tolist()
    return summary


def task_record(
    task: str,
    episodes: int,
    seed0: int,
    tune_episodes: int,
    refresh: str = "block",
    noise: ExecutionNoise = NO_NOISE,
) -> dict[str, Any]:
    seeds = range(seed0, seed0 + episodes)
    reactive, first = run_episodes(task, seeds, period=touch_period(refresh), noise=noise)
    record = {
        "task": task,
        "episodes": episodes,
        "test_seed0": seed0,
        "touch_refresh": refresh,
        "grip_noise_mm": noise.grip_mm,
        "arm_noise_mm": noise.arm_mm,
        "reactive": reactive.get("success", 0) / episodes,
        "reactive_failures": {k: v for k, v in reactive.items() if k != "success"},
        "first_reaction_step": reaction_summary(first),
        "best_touch_free": None,
    }
    if tune_episodes > 0:
        plan, tune_rate = best_touch_free(task, tune_episodes)
        touch_free, _ = run_episodes(task, seeds, reactive=False, plan=plan, noise=noise)
        record["best_touch_free"] = touch_free.get("success", 0) / episodes
        record["touch_free_failures"] = {k: v for k, v in touch_free.items() if k != "success"}
        record["touch_free_plan"] = plan
        record["touch_free_tuning"] = {"seed0": TUNE_SEED0, "episodes": tune_episodes, "success": tune_rate}
    return record


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m tacforcing.sim.expert_eval", description=__doc__)
    p.add_argument("--episodes", type=int, default=100, help="test episodes per task")
    p.add_argument("--seed0", type=int, default=900_000, help="first test seed")
    p.add_argument(
        "--tune-episodes",
        type=int,
        default=50,
        help="tuning episodes per touch-free plan (0: skip the search)",
    )
    p.add_argument("--task", default="all", choices=["all", *TASKS])
    p.add_argument(
        "--touch-refresh",
        default="block",
        type=lambda v: (touch_period(v), v)[1],
        help="how often the reactive expert reads touch: step, block, chunk, never or a number of steps",
    )
    p.add_argument(
        "--grip-noise-mm", type=millimetres, default=0.0, help="i.i.d. noise on every finger closure"
    )
    p.add_argument(
        "--arm-noise-mm", type=millimetres, default=0.0, help="i.i.d. noise on every wrist position"
    )
    p.add_argument("--json", help="write the records here (a list, one per task)")
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if args.episodes < 1 or args.tune_episodes < 0:
        parser().error("--episodes must be >= 1 and --tune-episodes >= 0")
    noise = ExecutionNoise(grip_mm=args.grip_noise_mm, arm_mm=args.arm_noise_mm)

    def one(task: str) -> dict[str, Any]:
        return task_record(task, args.episodes, args.seed0, args.tune_episodes, args.touch_refresh, noise)

    record_tasks(args.task, one, args.json)


if __name__ == "__main__":
    main()
