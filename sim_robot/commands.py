"""CLI plugins: `tacforcing collect` and `tacforcing bench sim`. Light: MuJoCo loads inside the command.

Each command's flags come from its options dataclass (:func:`tacforcing.client.options.add_options`);
the camera size defaults to the simulator spec's.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field

from tacforcing.client.options import add_options, options_from
from tacforcing.sim.spec import SPEC
from tacforcing.sim.workers import workers_field

ALL_TASKS = "all"  # the --task value that means every registered task
FORMATS = ("npz", "lerobot")  # npz + manifest (sim_robot/dataset.py) or LeRobotDataset v3.0


@dataclass(frozen=True)
class CollectOptions:
    task: str = field(metadata={"help": f"a task name (e.g. lift_can) or {ALL_TASKS}"})
    episodes: int = field(metadata={"min": 1, "help": "episodes per task"})
    out: str = field(metadata={"help": "output directory (resumes if it holds a manifest)"})
    seed: int = field(default=0, metadata={"help": "seed of the first episode; episode i uses seed+i"})
    image_size: int = field(default=SPEC.image_size, metadata={"min": 1, "help": "camera size, pixels"})
    format: str = field(
        default=FORMATS[0],
        metadata={
            "choices": FORMATS,
            "help": "npz (manifest + .npz per episode) or lerobot (LeRobotDataset v3.0)",
        },
    )
    noise_grip_mm: float = field(
        default=0.0,
        metadata={
            "help": "DART: execute the expert's finger closures plus N(0, this) mm (labels stay clean)"
        },
    )
    noise_arm_mm: float = field(
        default=0.0,
        metadata={
            "help": "DART: execute the expert's wrist positions plus N(0, this) mm (labels stay clean)"
        },
    )
    workers: int = workers_field("record in this many processes (the same files as one; npz format only)")


@dataclass(frozen=True)
class BenchSimOptions:
    json: str | None = field(default=None, metadata={"help": "also write the figures to this file"})
    task: str = "lift_can"
    image_size: int = field(default=SPEC.image_size, metadata={"min": 1, "help": "camera size, pixels"})
    repeats: int = field(
        default=5, metadata={"min": 1, "help": "replays of the episode per timing (medians)"}
    )
    quiet_only: bool = field(
        default=False, metadata={"help": "skip the second pass beside a second simulator process"}
    )


def register_collect(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("collect", help="record scripted-expert demonstrations in the simulator")
    add_options(p, CollectOptions)
    p.set_defaults(func=lambda args: collect_command(options_from(args, CollectOptions)))


def collect_command(opts: CollectOptions) -> int:
    """Record the demonstrations (resuming), print how many succeeded; 0 on success."""
    from tacforcing.client.threads import apply_thread_policy

    apply_thread_policy(1)  # numpy's BLAS on one thread: a sweep's processes share the cores
    from tacforcing.sim.collect import collect
    from tacforcing.sim.dart import ExecutionNoise
    from tacforcing.sim.registry import TASKS, check_task

    tasks = list(TASKS) if check_task(opts.task, allow=ALL_TASKS) == ALL_TASKS else [opts.task]
    noise = ExecutionNoise(grip_mm=opts.noise_grip_mm, arm_mm=opts.noise_arm_mm)
    if opts.format == "lerobot" and noise.active:
        raise ValueError("--noise-grip-mm / --noise-arm-mm record the npz format only")
    if opts.format == "lerobot" and opts.workers > 1:
        raise ValueError("--workers records the npz format only")
    if opts.format == "lerobot":
        from tacforcing.sim.lerobot_collect import collect_lerobot

        rows = collect_lerobot(tasks, opts.episodes, opts.out, seed=opts.seed, image_size=opts.image_size)
        ok = sum(r["tacforcing/success"] for r in rows)
        print(f"{len(rows)} episodes in {opts.out} (LeRobotDataset v3.0; {ok} successful)")
        return 0
    manifest = collect(
        tasks,
        opts.episodes,
        opts.out,
        seed=opts.seed,
        image_size=opts.image_size,
        noise=noise,
        workers=opts.workers,
    )
    ok = sum(e["success"] for e in manifest["episodes"])
    print(f"{len(manifest['episodes'])} episodes in {opts.out} ({ok} successful)")
    return 0


def register_bench(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sim", help="simulator speed: physics, tactile, rendering, demos per minute")
    add_options(p, BenchSimOptions)
    p.set_defaults(func=lambda args: bench_command(options_from(args, BenchSimOptions)))


def bench_command(opts: BenchSimOptions) -> int:
    """Measure the simulator, print the figures as JSON (and write them if asked); 0 on success."""
    from tacforcing.client.threads import apply_thread_policy

    apply_thread_policy(1)  # as collect runs (the second job inherits it)
    from tacforcing.sim.bench import run_bench

    result = run_bench(opts.task, opts.image_size, repeats=opts.repeats, beside=not opts.quiet_only)
    text = json.dumps(result, indent=1)
    print(text)
    if opts.json:
        with open(opts.json, "w") as f:
            f.write(text + "\n")
    return 0
