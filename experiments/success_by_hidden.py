"""Closed-loop success against a task's hidden parameter: what a policy does without touch, and with it.

    python -m experiments.success_by_hidden EVAL.json [EVAL.json ...] \\
        --task insert_peg [--key hole_offset_y] [--bins 4] [--abs] [--json OUT]

Each episode of a ``tacforcing eval --json`` summary names its task and seed; resetting the simulator
with that seed gives back the hidden parameter the episode ran with (the seed alone decides the scene),
so no evaluation has to be rerun. Episodes are put into equal-count bins of the parameter, and each bin
reports successes and the failure modes. A policy blind to the parameter succeeds alike in every bin
only where the parameter does not matter.

``--since KEY`` names a hidden control step (lift_can's ``fill_onset``): every failure is also counted
as before or after that step (its failing action, ``steps`` − 1, against the step), with the median
steps after it. A can crushed before its fill began was gripped too hard empty; one that slipped or
dropped after it was not gripped harder as it filled (a reaction missing, late or too small).
"""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def default_key(task: str) -> str:
    """The hidden parameter that decides the task, as the task class declares it (`Task.decisive`)."""
    from tacforcing.sim.registry import task_classes

    return task_classes()[task].decisive


def hidden_values(task: str, seeds: Sequence[int], key: str) -> dict[int, float]:
    """The hidden parameter `key` of `task` for each seed, from a reset of the simulator (no rendering)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from tacforcing.sim import make_env

    env = make_env(task, render=False, tactile=False)
    values = {}
    for seed in seeds:
        env.reset(seed=int(seed))
        if key not in env.task.hidden:
            raise SystemExit(f"{task} has no hidden {key!r}; it has: {sorted(env.task.hidden)}")
        values[int(seed)] = float(env.task.hidden[key])
    env.close()
    return values


def bin_episodes(
    episodes: list[dict[str, Any]], values: dict[int, float], bins: int, absolute: bool
) -> list[dict]:
    """Equal-count bins of the parameter: range, episodes, successes and failure modes per bin."""
    keyed = sorted(episodes, key=lambda e: abs(values[e["seed"]]) if absolute else values[e["seed"]])
    rows = []
    for part in np.array_split(np.arange(len(keyed)), bins):
        chunk = [keyed[i] for i in part]
        if not chunk:
            continue
        vals = [abs(values[e["seed"]]) if absolute else values[e["seed"]] for e in chunk]
        rows.append(
            {
                "low": min(vals),
                "high": max(vals),
                "episodes": len(chunk),
                "successes": sum(bool(e["success"]) for e in chunk),
                "failures": dict(Counter(e["failure"] for e in chunk if not e["success"])),
            }
        )
    return rows


def failure_phases(episodes: list[dict[str, Any]], steps_at: dict[int, float]) -> dict[str, Any]:
    """Failure modes before and after each episode's hidden step, and the median steps after it."""
    before: Counter[str] = Counter()
    after: Counter[str] = Counter()
    offsets = []
    for e in episodes:
        if e["success"]:
            continue
        offset = e["steps"] - 1 - steps_at[e["seed"]]  # the failing action against the hidden step
        (before if offset < 0 else after)[e["failure"]] += 1
        if offset >= 0:
            offsets.append(offset)
    return {
        "before": dict(before),
        "after": dict(after),
        "after_steps_median": float(np.median(offsets)) if offsets else None,
    }


def _summaries(paths: Sequence[Path], task: str) -> tuple[dict[str, list[dict]], list[int]]:
    summaries = {
        p.name: [e for e in json.loads(p.read_text())["episodes"] if e["task"] == task] for p in paths
    }
    seeds = sorted({e["seed"] for eps in summaries.values() for e in eps})
    if not seeds:
        raise SystemExit(f"no {task} episodes in {[str(p) for p in paths]}")
    return summaries, seeds


def analyse(paths: Sequence[Path], task: str, key: str, bins: int, absolute: bool) -> dict[str, list[dict]]:
    """{eval file name: bins} for every summary in `paths` (one reset per distinct seed)."""
    summaries, seeds = _summaries(paths, task)
    values = hidden_values(task, seeds, key)
    return {name: bin_episodes(eps, values, bins, absolute) for name, eps in summaries.items()}


def analyse_phases(paths: Sequence[Path], task: str, since: str) -> dict[str, dict[str, Any]]:
    """{eval file name: failure phases} against the hidden step `since` of every episode."""
    summaries, seeds = _summaries(paths, task)
    steps_at = hidden_values(task, seeds, since)
    return {name: failure_phases(eps, steps_at) for name, eps in summaries.items()}


def format_table(result: dict[str, list[dict]], key: str, absolute: bool) -> str:
    label = f"|{key}|" if absolute else key
    lines = []
    for name, rows in result.items():
        lines.append(name)
        for r in rows:
            modes = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())) or "-"
            lines.append(
                f"  {label} {r['low']:+.4g} .. {r['high']:+.4g}: {r['successes']}/{r['episodes']} succeed; {modes}"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("evals", nargs="+", type=Path, help="tacforcing eval --json summaries")
    from tacforcing.sim.registry import TASKS

    parser.add_argument("--task", required=True, choices=TASKS)
    parser.add_argument("--key", help="hidden parameter (default: the task's deciding one)")
    parser.add_argument("--bins", type=int, default=4)
    parser.add_argument("--abs", action="store_true", help="bin by the parameter's magnitude")
    parser.add_argument("--since", help="a hidden control step: failures before / after it")
    parser.add_argument("--json", type=Path, help="write the bins here")
    args = parser.parse_args(argv)
    key = args.key or default_key(args.task)
    result = analyse(args.evals, args.task, key, args.bins, args.abs)
    print(format_table(result, key, args.abs))
    record: dict[str, Any] = {"task": args.task, "key": key, "abs": args.abs, "bins": result}
    if args.since:
        record["since"] = args.since
        record["phases"] = analyse_phases(args.evals, args.task, args.since)
        for name, phases in record["phases"].items():
            print(f"{name}: failures before {args.since} {phases['before']}, after {phases['after']}")
    if args.json:
        args.json.write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
