"""Offline metrics of a checkpoint on held-out expert episodes, beside closed-loop success.

    python -m experiments.offline_metrics CHECKPOINT [--episodes 20] [--seed0 400000] [--json F]

The reactive expert runs on held-out seeds (never demonstrated, never evaluated), recording at each
chunk start the observation, the touch at every block boundary, the actions and whether the expert
reacted at that boundary (its correction, `Expert.corrections`, was non-zero). Then, per chunk:

* **per-block action error**: streaming sampling replayed with the recorded touch (push k carries
  the touch the expert felt after block k), MSE to the expert's actions in normalised action units
  per block, split into blocks that contain an expert reaction and blocks that do not;
* **touch-swap sensitivity**: the same chunk with the touch from block 2 on replaced by another
  episode's (same task, same time), the mean |change| of each block's actions (normalised). A policy
  blind to execution-time touch moves nothing; one that reads it moves the blocks after the swap.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class Chunk:
    task: str
    seed: int
    start: int
    observation: dict[str, Any]
    touch: np.ndarray  # (K, M, C, h, w): the frame at each block boundary t + k·B
    actions: np.ndarray  # (H, d_a), padded with the episode's last action
    reacted: np.ndarray  # (K,) bool: the expert changed its plan at block k's first step


def expert_chunks(task: str, seeds: range, num_blocks: int, block: int, image_size: int) -> list[Chunk]:
    """Every block-aligned chunk of the reactive expert's episodes on ``seeds``."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, image_size=image_size, render=False)
    expert = make_expert(task, env)
    chunks = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        expert.reset()
        expert.corrections = []
        frames, touches, actions, done = {}, [], [], False
        while not done:
            if expert.t % (num_blocks * block) == 0:  # the policy looks at the cameras once per chunk
                frames[expert.t] = {**obs, "images": env.unwrapped.camera_frames()}
            touches.append(obs["tactile"])
            actions.append(expert.act(obs))
            obs, _, terminated, truncated, _ = env.step(actions[-1])
            done = terminated or truncated
        reacted_at = {step for step, _, _, delta in expert.corrections if np.abs(delta).max() > 1e-9}
        chunks += _split(
            task, seed, frames, np.array(touches), np.array(actions), reacted_at, num_blocks, block
        )
    env.close()
    return chunks


def _split(
    task: str,
    seed: int,
    frames: dict[int, dict[str, Any]],
    touches: np.ndarray,
    actions: np.ndarray,
    reacted_at: set[int],
    num_blocks: int,
    block: int,
) -> list[Chunk]:
    horizon, last = num_blocks * block, len(actions) - 1
    out = []
    for start, observation in frames.items():
        steps = np.minimum(np.arange(start, start + horizon), last)
        bounds = start + np.arange(num_blocks) * block
        out.append(
            Chunk(
                task,
                seed,
                start,
                observation,
                touches[np.minimum(bounds, last)],
                actions[steps],
                np.array([b in reacted_at for b in bounds]),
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


def chunk_metrics(policy: Any, chunk: Chunk, swap_touch: np.ndarray | None) -> dict[str, np.ndarray]:
    cfg, norm = policy.config, policy.norm
    k, b = cfg.num_blocks, cfg.block_size
    own = stream_chunk(policy, chunk, chunk.touch)
    scale = np.asarray(norm.action_std, np.float64)
    err = (((own.reshape(k * b, -1) - chunk.actions) / scale) ** 2).mean(axis=1).reshape(k, b).mean(axis=1)
    out = {"error": err, "reacted": chunk.reacted}
    if swap_touch is not None:
        touch = chunk.touch.copy()
        touch[1:] = swap_touch[1:]
        moved = np.abs((stream_chunk(policy, chunk, touch) - own) / scale).mean(axis=(1, 2))
        out["swap"] = moved
    return out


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
        err = np.stack([r["error"] for r in rows])
        reacted = np.stack([r["reacted"] for r in rows])
        swaps = [r["swap"] for r in rows if "swap" in r]
        report[task] = {
            "chunks": len(rows),
            "per_block_error": err.mean(axis=0).round(4).tolist(),
            "error_reaction_blocks": float(err[reacted].mean()) if reacted.any() else None,
            "error_other_blocks": float(err[~reacted].mean()),
            "reaction_blocks": int(reacted.sum()),
            "swap_sensitivity_per_block": np.mean(swaps, axis=0).round(4).tolist() if swaps else None,
        }
    return report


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
