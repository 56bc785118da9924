"""`tacforcing bench train`: training throughput of the default configuration, evaluation speed."""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import torch

from tacforcing.server.benchmarks.options import BenchTrainOptions


def training_throughput(steps: int, batch_size: int, image_size: int, preset: str) -> dict:
    from tacforcing.server.training.random_demos import write_random_demos
    from tacforcing.server.training.trainer import Trainer, TrainOptions

    with tempfile.TemporaryDirectory() as tmp:
        data = write_random_demos(Path(tmp) / "demos", episodes=4, length=60, image_size=image_size)
        opts = TrainOptions(
            data=data,
            out=str(Path(tmp) / "run"),
            steps=steps + 3,
            batch_size=batch_size,
            preset=preset,
            val_every=10**9,
        )
        trainer = Trainer(opts)
        for _ in range(3):  # warm-up
            trainer.train_step()
        t0 = time.perf_counter()
        for _ in range(steps):
            trainer.train_step()
        wall = time.perf_counter() - t0
    return {
        "train_samples_per_s": steps * batch_size / wall,
        "train_s_per_1000_steps": 1000 * wall / steps,
        "train_batch_size": batch_size,
        "train_preset": preset,
        "train_image_size": image_size,
    }


def eval_speed(checkpoint: str | None, episodes: int) -> dict:
    from tacforcing.server.evaluation.demo import shipped_checkpoint
    from tacforcing.server.evaluation.rollout import EvalPlan, evaluate, load_policy
    from tacforcing.sim import TASKS

    policy = load_policy(str(checkpoint or shipped_checkpoint()))
    t0 = time.perf_counter()
    results = evaluate(policy, EvalPlan(list(TASKS), episodes), progress=False)
    wall = time.perf_counter() - t0
    return {
        "eval_episodes_per_min": 60 * len(results) / wall,
        "eval_episodes": len(results),
        "eval_control_steps_per_s": sum(r.steps for r in results) / wall,
    }


def bench_train_command(args: BenchTrainOptions) -> int:
    result = {
        "torch_threads": torch.get_num_threads(),
        **training_throughput(args.steps, args.batch_size, args.image_size, args.preset),
        **eval_speed(args.checkpoint, args.eval_episodes),
    }
    print(
        f"training ({result['train_preset']} preset, {result['train_image_size']} px, batch {args.batch_size}): "
        f"{result['train_samples_per_s']:.0f} samples/s, {result['train_s_per_1000_steps']:.0f} s per 1000 steps"
    )
    print(
        f"evaluation (inproc, shipped checkpoint): {result['eval_episodes_per_min']:.1f} episodes/min, "
        f"{result['eval_control_steps_per_s']:.0f} control steps/s"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, sort_keys=True))
        print(f"wrote {args.json}")
    return 0
