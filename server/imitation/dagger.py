"""DAgger rounds (Ross et al., 2011): train, roll the policy out, let the expert label every state it
visited, aggregate, train again — one command, resumable from what is on disk.

    OUT/data/                  every episode: the demonstrations (hard links) + each round's rollouts
                               (dagger/round_R/<task>/ep_<seed>.npz; ``executor: "policy"``)
    OUT/round_R/data/          the manifest round R trained on (demonstrations + rollouts of rounds
                               1 … R), frozen when its training starts; files point into OUT/data
    OUT/round_R/train/         the trainer's run folder (checkpoint/, train_state.pt, log.jsonl)
    OUT/dagger.json            per round: what it trained on, its rollouts' success and label gap

Round R trains on its manifest (resuming an interrupted training), then its policy drives
``--episodes`` fresh seeds per task through the in-process evaluation path with the expert labelling
beside it (:mod:`.labelling`); those episodes, failed ones included, are what round R+1 adds. The
success of round R is that of its rollouts: seeds no policy trained on. Every round trains from
scratch with the same options: rounds differ only in their data.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from tacforcing.server.imitation.options import ROUND_SEEDS, DaggerOptions
from tacforcing.server.imitation.reactions import reaction_summary
from tacforcing.server.imitation.store import DATA, RolloutStore, round_view, seed_data
from tacforcing.server.training.options import TrainOptions
from tacforcing.sim.dataset import read_manifest

RECORD = "dagger.json"


def trained(checkpoint: Path, steps: int) -> bool:
    meta = checkpoint / "meta.json"
    return meta.exists() and int(json.loads(meta.read_text()).get("step", 0)) >= steps


def train_round(opts: DaggerOptions, root: Path, r: int) -> Path:
    """Round ``r``'s checkpoint: trained (or its training resumed) unless it is complete."""
    out = root / f"round_{r}" / "train"
    checkpoint = out / "checkpoint"
    if trained(checkpoint, opts.steps):
        return checkpoint
    from tacforcing.server.training.trainer import Trainer

    base = {f.name: getattr(opts, f.name) for f in dataclasses.fields(TrainOptions)}
    Trainer(TrainOptions(**{**base, "data": str(round_view(root, r)), "out": str(out)})).run()
    return checkpoint


def round_seeds(opts: DaggerOptions, r: int) -> list[int]:
    first = opts.rollout_seed0 + r * ROUND_SEEDS
    return list(range(first, first + opts.episodes))


def contiguous_runs(seeds: list[int]) -> list[tuple[int, int]]:
    """(first, count) of each run of consecutive seeds, in order."""
    runs: list[tuple[int, int]] = []
    for s in sorted(seeds):
        if runs and runs[-1][0] + runs[-1][1] == s:
            runs[-1] = (runs[-1][0], runs[-1][1] + 1)
        else:
            runs.append((s, 1))
    return runs


def collect_rollouts(
    policy: Any, tasks: list[str], seeds: list[int], store: RolloutStore, progress: bool
) -> int:
    """Roll ``policy`` out on the ``seeds`` of every task not stored yet, the expert labelling each
    step; returns how many of them the control loop aborted (stored, as failure ``aborted``)."""
    for task in tasks:
        done = store.done(task)
        for first, count in contiguous_runs([s for s in seeds if s not in done]):
            rollout_run(policy, task, first, count, store, progress)
    return sum(e["failure"] == "aborted" for e in store.rollouts() if e["seed"] in seeds)


def rollout_run(policy: Any, task: str, first: int, count: int, store: RolloutStore, progress: bool) -> None:
    """Seeds ``first`` … ``first + count − 1`` of ``task`` through the in-process evaluation path; an
    interruption stores nothing of the episode it stopped."""
    from tacforcing.server.evaluation.rollout import EvalPlan, evaluate
    from tacforcing.server.imitation.labelling import LabellingRobot

    robots: list[LabellingRobot] = []

    def robot_for(name: str, size: int) -> LabellingRobot:
        robots.append(LabellingRobot(name, size, store.sink(task)))
        return robots[-1]

    try:
        with quiet_loop():
            evaluate(policy, EvalPlan([task], count, first), progress, robot_for=robot_for)
        for robot in robots:
            robot.store_pending()  # the last episode, if the control loop gave it up
    finally:
        for robot in robots:
            robot.close()


@contextlib.contextmanager
def quiet_loop() -> Iterator[None]:
    """The control loop's per-block warnings off: an early round's policy has many blocks refused by
    the safety checks, and the episodes it aborts are counted per round instead."""
    logger = logging.getLogger("tacforcing.client.loop")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def round_summary(manifest: dict[str, Any], r: int, trained_on: int, checkpoint: Path) -> dict[str, Any]:
    """Round ``r``'s record: its training set's size and its policy's rollouts (stored as round r+1)."""
    rollouts = [e for e in manifest["episodes"] if e.get("round") == r + 1]
    per_task: dict[str, Any] = {}
    for task in sorted({e["task"] for e in rollouts}):
        mine = [e for e in rollouts if e["task"] == task]
        failures = Counter(e["failure"] or "timeout" for e in mine if not e["success"])
        per_task[task] = {
            "episodes": len(mine),
            "success": sum(e["success"] for e in mine) / len(mine),
            "failures": dict(failures),
        }
    gaps = [e["label_gap_mm"] for e in rollouts]
    return {
        "round": r,
        "checkpoint": str(checkpoint),
        "trained_on_episodes": trained_on,
        "rollout_episodes": len(rollouts),
        "success": sum(e["success"] for e in rollouts) / max(1, len(rollouts)),
        "per_task": per_task,
        "label_gap_mm": {k: float(np.mean([g[k] for g in gaps])) for k in ("grip", "arm")} if gaps else None,
        "reaction": reaction_summary([rec for e in rollouts for rec in e.get("reactions", [])]),
    }


def run_round(opts: DaggerOptions, root: Path, r: int, tasks: list[str]) -> dict[str, Any]:
    """Train round ``r`` (or resume it), roll its policy out (or finish the rollouts), summarise."""
    from tacforcing.server.evaluation.rollout import load_policy
    from tacforcing.sim.dataset import open_dataset

    checkpoint = train_round(opts, root, r)
    policy = load_policy(str(checkpoint), opts.device)
    store = RolloutStore(root / DATA, r + 1, policy.model_id)
    aborted = collect_rollouts(policy, tasks, round_seeds(opts, r), store, progress=True)
    if aborted:
        print(f"{aborted} rollout(s) of round {r} aborted by the control loop (stored: their labels hold)")
    trained_on = len(open_dataset(round_view(root, r)))
    return round_summary(read_manifest(root / DATA), r, trained_on, checkpoint)


def run_dagger(opts: DaggerOptions) -> dict[str, Any]:
    """Rounds 0 … ``opts.rounds``, each resumed from what is on disk; returns (and writes) the record."""
    from tacforcing.server.evaluation.rollout import task_list
    from tacforcing.sim.lerobot_format import is_lerobot_dataset

    if is_lerobot_dataset(opts.data):
        raise ValueError(
            f"{opts.data}: DAgger starts from an npz demonstration folder (collect --format npz)"
        )
    root, tasks = Path(opts.out), task_list(opts.task)
    seed_data(root / DATA, opts.data)
    record: dict[str, Any] = {"demonstrations": opts.data, "tasks": tasks, "rounds": []}
    for r in range(opts.rounds + 1):
        print(f"DAgger round {r} of {opts.rounds}", flush=True)
        record["rounds"].append(run_round(opts, root, r, tasks))
        (root / RECORD).write_text(json.dumps(record, indent=1))
        print(round_line(record["rounds"][-1]), flush=True)
    return record


def round_line(summary: dict[str, Any]) -> str:
    tasks = " ".join(f"{t} {v['success']:.0%}" for t, v in summary["per_task"].items())
    gap = summary["label_gap_mm"] or {}
    reaction = summary["reaction"]
    reacted = (
        f"; reactions: the policy held half the correction within 2 blocks at {reaction['policy_reacted_fraction']:.0%} "
        f"of {reaction['onsets']} onsets (expert {reaction['expert_reacted_fraction']:.0%})"
        if reaction
        else "; no expert reaction onsets"
    )
    return (
        f"round {summary['round']}: trained on {summary['trained_on_episodes']} episodes, rollouts "
        f"{summary['success']:.0%} of {summary['rollout_episodes']} ({tasks}); policy - expert "
        f"grip {gap.get('grip', float('nan')):.2f} mm, arm {gap.get('arm', float('nan')):.2f} mm" + reacted
    )


def dagger_command(opts: DaggerOptions) -> int:
    """`tacforcing dagger`: run (resuming) every round, print a line per round; 0 on success."""
    record = run_dagger(opts)
    print(f"wrote {Path(opts.out) / RECORD} ({len(record['rounds'])} rounds)")
    return 0
