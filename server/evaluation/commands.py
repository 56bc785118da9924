"""`tacforcing eval`: run the plan, print the table, write JSON."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from tacforcing.server.evaluation.report import markdown_table, summarise
from tacforcing.server.evaluation.rollout import EVAL_SEED0, EvalPlan, evaluate, load_policy


def eval_command(args: argparse.Namespace) -> int:
    from tacforcing.sim import TASKS

    tasks = list(TASKS) if args.task == "all" else [args.task]
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise SystemExit(f"unknown task {unknown[0]!r}; tasks: {', '.join(TASKS)}")
    policy = load_policy(args.checkpoint, args.device, args.steps_per_block)
    plan = EvalPlan(tasks, args.episodes, EVAL_SEED0 if args.seed0 is None else args.seed0, args.transport)
    results = evaluate(policy, plan)
    summary = summarise(results)
    label = f"{policy.config.mode}" + (f" w={policy.config.window}" if policy.config.window else "")
    print(markdown_table(summary, label))
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "checkpoint": str(args.checkpoint),
                    "model_id": policy.model_id,
                    "mode": policy.config.mode,
                    "window": policy.config.window,
                    "steps_per_block": policy.config.steps_per_block,
                    "plan": asdict(plan),
                    "summary": summary,
                    "episodes": [asdict(r) for r in results],
                },
                indent=2,
            )
        )
        print(f"wrote {args.json}")
    return 0
