"""Offline metrics of a checkpoint on held-out expert episodes, beside closed-loop success.

    python -m experiments.offline_metrics CHECKPOINT [--episodes 20] [--seed0 400000] [--json F]

The reactive expert runs on held-out seeds (never demonstrated, never evaluated), recording at each
chunk start the observation, the touch at every block boundary, the actions and whether the expert
reacted at that boundary (its correction, `Expert.corrections`, was non-zero). Then, per chunk:

* **per-block action error**: streaming sampling replayed with the recorded touch (push k carries
  the touch the expert felt after block k), MSE to the expert's actions in normalised action units
  per block, split into blocks that contain an expert reaction and blocks that do not; and the RMS
  error in millimetres of the finger closures and of the wrist positions (``rms_error_mm``: the
  learned policy's error on the expert's states, the noise level DART demonstrations should use);
* **touch-swap sensitivity**: the same chunk with the touch from block 2 on replaced by another
  episode's (same task, same time), the mean |change| of each block's actions (normalised). A policy
  blind to execution-time touch moves nothing; one that reads it moves the blocks after the swap.
  The **expert's own** sensitivity to the same swap sits beside it (an open-loop replay of its plan
  state from the chunk start, :mod:`experiments.reaction`), and ``swap_ratio`` is the policy's mean
  over blocks 2 … K divided by the expert's;
* **reaction latency**: at every onset of an expert reaction inside a chunk, the steps until the
  policy's and the expert's commands have moved half the expert's response in the onset's block away
  from what they command when the touch stays as it was before the onset (:mod:`experiments.reaction`).
"""

from __future__ import annotations

import argparse
import copy
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from experiments.reaction import (
    ExpertTrace,
    clone_expert,
    expert_replay,
    held_touch,
    onsets,
    reaction_record,
    reaction_summary,
)
from tacforcing.sim.dart import ARM_CHANNELS, GRIP_CHANNELS


@dataclass
class Chunk:
    task: str
    seed: int
    start: int
    observation: dict[str, Any]
    touch: np.ndarray  # (K, M, C, h, w): the frame at each block boundary t + k·B
    actions: np.ndarray  # (H, d_a), padded with the episode's last action
    reacted: np.ndarray  # (K,) bool: the expert changed its plan at block k's first step
    expert: ExpertTrace | None = None  # what a replay of the expert over this chunk needs


@dataclass
class EpisodeTrace:
    """One expert episode, step by step (frames and expert clones at chunk starts only)."""

    frames: dict[int, dict[str, Any]]
    experts: dict[int, Any]
    touches: list[np.ndarray]
    actions: list[np.ndarray]
    proprio: list[np.ndarray]
    privileged: list[dict[str, Any]]


def expert_chunks(task: str, seeds: range, num_blocks: int, block: int, image_size: int) -> list[Chunk]:
    """Every block-aligned chunk of the reactive expert's episodes on ``seeds``."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, image_size=image_size, render=False)
    expert = make_expert(task, env)
    chunks = []
    for seed in seeds:
        trace = record_episode(env, expert, seed, num_blocks * block)
        reacted_at = {step for step, _, _, delta in expert.corrections if np.abs(delta).max() > 1e-9}
        chunks += _split(task, seed, trace, reacted_at, num_blocks, block)
    env.close()
    return chunks


def record_episode(env: Any, expert: Any, seed: int, horizon: int) -> EpisodeTrace:
    obs, _ = env.reset(seed=seed)
    expert.reset()
    expert.corrections = []
    trace, done = EpisodeTrace({}, {}, [], [], [], []), False
    while not done:
        if expert.t % horizon == 0:  # the policy looks at the cameras once per chunk
            trace.frames[expert.t] = {**obs, "images": env.unwrapped.camera_frames()}
            trace.experts[expert.t] = clone_expert(expert)
        trace.touches.append(obs["tactile"])
        trace.proprio.append(obs["proprio"])
        trace.privileged.append(copy.deepcopy(env.unwrapped.privileged()))  # not views of the physics
        trace.actions.append(expert.act(obs))
        obs, _, terminated, truncated, _ = env.step(trace.actions[-1])
        done = terminated or truncated
    return trace


def _split(
    task: str, seed: int, trace: EpisodeTrace, reacted_at: set[int], num_blocks: int, block: int
) -> list[Chunk]:
    horizon, last = num_blocks * block, len(trace.actions) - 1
    touches, actions, proprio = np.array(trace.touches), np.array(trace.actions), np.array(trace.proprio)
    out = []
    for start, observation in trace.frames.items():
        steps = np.minimum(np.arange(start, start + horizon), last)
        bounds = start + np.arange(num_blocks) * block
        replay = ExpertTrace(
            trace.experts[start], proprio[steps], trace.privileged, observation["instruction"]
        )
        out.append(
            Chunk(
                task,
                seed,
                start,
                observation,
                touches[np.minimum(bounds, last)],
                actions[steps],
                np.array([b in reacted_at for b in bounds]),
                replay,
            )
        )
    return out


def stream_chunk(policy: Any, chunk: Chunk, touch: np.ndarray, seed: int = 0) -> np.ndarray:
    """(K, B, d_a) blocks of one chunk, push k carrying ``touch[k]``."""
    k = policy.config.num_blocks
    state, first = policy.start(chunk.observation, touch[0], seed)
    blocks = [first]
    for i in range(1, k):
        state, block = policy.step(state, touch[i])
        blocks.append(block)
    return np.stack(blocks)


def chunk_metrics(policy: Any, chunk: Chunk, swap_touch: np.ndarray | None) -> dict[str, Any]:
    cfg, norm = policy.config, policy.norm
    k, b = cfg.num_blocks, cfg.block_size
    own = stream_chunk(policy, chunk, chunk.touch)
    scale = np.asarray(norm.action_std, np.float64)
    err = (((own.reshape(k * b, -1) - chunk.actions) / scale) ** 2).mean(axis=1).reshape(k, b).mean(axis=1)
    sq_mm = ((own.reshape(k * b, -1) - chunk.actions) * 1e3) ** 2
    out: dict[str, Any] = {"error": err, "reacted": chunk.reacted, "sq_error_mm": sq_mm}
    expert_own = None if chunk.expert is None else expert_replay(chunk.expert, chunk.touch, b)
    if swap_touch is not None:
        touch = chunk.touch.copy()
        touch[1:] = swap_touch[1:]
        out["swap"] = np.abs((stream_chunk(policy, chunk, touch) - own) / scale).mean(axis=(1, 2))
        if expert_own is not None:
            swapped = expert_replay(chunk.expert, touch, b)
            out["expert_swap"] = np.abs((swapped - expert_own) / scale).mean(axis=(1, 2))
    if expert_own is not None:
        out["reactions"] = chunk_reactions(policy, chunk, own, expert_own, scale)
    return out


def chunk_reactions(
    policy: Any, chunk: Chunk, own: np.ndarray, expert_own: np.ndarray, scale: np.ndarray
) -> list[dict[str, Any]]:
    """A reaction record per onset of an expert reaction inside the chunk (experiments.reaction)."""
    assert chunk.expert is not None
    records = []
    for k in onsets(chunk.reacted):
        held = held_touch(chunk.touch, k)
        expert_held = expert_replay(chunk.expert, held, policy.config.block_size)
        record = reaction_record(expert_own, expert_held, own, stream_chunk(policy, chunk, held), k, scale)
        if record is not None:
            records.append(record)
    return records


def offline_metrics(policy: Any, tasks: list[str], seeds: range) -> dict[str, Any]:
    cfg = policy.config
    size = cfg.image_size[0]
    report: dict[str, Any] = {}
    for task in tasks:
        chunks = expert_chunks(task, seeds, cfg.num_blocks, cfg.block_size, size)
        partner = {
            (c.start, c.seed): next((o for o in chunks if o.start == c.start and o.seed != c.seed), None)
            for c in chunks
        }
        rows = [
            chunk_metrics(
                policy, c, None if partner[(c.start, c.seed)] is None else partner[(c.start, c.seed)].touch
            )
            for c in chunks
        ]
        report[task] = task_report(rows)
    return report


def task_report(rows: list[dict[str, Any]]) -> dict[str, Any]:
    err = np.stack([r["error"] for r in rows])
    reacted = np.stack([r["reacted"] for r in rows])
    swaps = [r["swap"] for r in rows if "swap" in r]
    expert_swaps = [r["expert_swap"] for r in rows if "expert_swap" in r]
    policy_swap = np.mean(swaps, axis=0) if swaps else None
    expert_swap = np.mean(expert_swaps, axis=0) if expert_swaps else None
    ratio = None
    if policy_swap is not None and expert_swap is not None and expert_swap[1:].mean() > 0:
        ratio = float(policy_swap[1:].mean() / expert_swap[1:].mean())
    sq_mm = np.concatenate([r["sq_error_mm"] for r in rows])
    return {
        "chunks": len(rows),
        "rms_error_mm": {
            group: round(float(np.sqrt(sq_mm[:, list(channels)].mean())), 3)
            for group, channels in (("grip", GRIP_CHANNELS), ("arm", ARM_CHANNELS))
        },
        "per_block_error": err.mean(axis=0).round(4).tolist(),
        "error_reaction_blocks": float(err[reacted].mean()) if reacted.any() else None,
        "error_other_blocks": float(err[~reacted].mean()),
        "reaction_blocks": int(reacted.sum()),
        "swap_sensitivity_per_block": policy_swap.round(4).tolist() if policy_swap is not None else None,
        "expert_swap_sensitivity_per_block": expert_swap.round(4).tolist()
        if expert_swap is not None
        else None,
        "swap_ratio": ratio,
        "reaction": reaction_summary([rec for r in rows for rec in r.get("reactions", [])]),
    }


def main() -> None:
    from tacforcing.server.evaluation.rollout import load_policy
    from tacforcing.sim import TASKS

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint")
    parser.add_argument("--task", default="all", choices=["all", *TASKS])
    parser.add_argument("--episodes", type=int, default=20, help="held-out expert episodes per task")
    parser.add_argument("--seed0", type=int, default=400_000)
    parser.add_argument("--json")
    args = parser.parse_args()
    policy = load_policy(args.checkpoint)
    tasks = list(TASKS) if args.task == "all" else [args.task]
    report = {
        "checkpoint": args.checkpoint,
        "mode": policy.config.mode,
        "seed0": args.seed0,
        "tasks": offline_metrics(policy, tasks, range(args.seed0, args.seed0 + args.episodes)),
    }
    print(json.dumps(report, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
