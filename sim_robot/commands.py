"""CLI plugins: `tacforcing collect` and `tacforcing bench sim`. Light: MuJoCo loads inside the command."""

from __future__ import annotations

import argparse
import json


def register_collect(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("collect", help="record scripted-expert demonstrations in the simulator")
    p.add_argument("--task", required=True, help="a task name (e.g. lift_can) or 'all'")
    p.add_argument("--episodes", type=int, required=True, help="episodes per task")
    p.add_argument("--out", required=True, help="output directory (resumes if it holds a manifest)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed+i")
    p.add_argument("--image-size", type=int, default=64)
    p.set_defaults(func=_collect)


def _collect(args: argparse.Namespace) -> int:
    from tacforcing.sim.collect import collect
    from tacforcing.sim.registry import TASKS

    tasks = list(TASKS) if args.task == "all" else [args.task]
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise SystemExit(f"unknown task {unknown[0]!r}; choose from {', '.join(TASKS)} or all")
    manifest = collect(tasks, args.episodes, args.out, seed=args.seed, image_size=args.image_size)
    ok = sum(e["success"] for e in manifest["episodes"])
    print(f"{len(manifest['episodes'])} episodes in {args.out} ({ok} successful)")
    return 0


def register_bench(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sim", help="simulator speed: physics, tactile, rendering, demos per minute")
    p.add_argument("--json", default=None, help="also write the figures to this file")
    p.add_argument("--task", default="lift_can")
    p.add_argument("--image-size", type=int, default=64)
    p.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    from tacforcing.sim.bench import run_bench

    result = run_bench(task=args.task, image_size=args.image_size)
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    return 0
