"""`tacforcing eval`: run the plan, print the table, write JSON."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from tacforcing.client.threads import apply_thread_policy
from tacforcing.server.evaluation.options import EvalOptions
from tacforcing.sim.spec import SIMULATOR_VERSION


def eval_command(args: EvalOptions) -> int:
    """Evaluate the checkpoint, print the table, write the JSON record if asked; 0 on success."""
    apply_thread_policy(args.torch_threads)  # as server/commands.py did; again for direct callers
    from tacforcing.server.evaluation.report import markdown_table, summarise
    from tacforcing.server.evaluation.rollout import (
        EvalPlan,
        PolicySpec,
        evaluate,
        evaluate_in_workers,
        task_list,
    )

    tasks = task_list(args.task)
    spec = PolicySpec(
        args.checkpoint, args.device, args.steps_per_block, args.noise_scale, args.continuity_actions
    )
    policy = spec.load()
    plan = EvalPlan(tasks, args.episodes, args.seed0, args.transport)
    results = (
        evaluate(policy, plan)
        if args.workers == 1
        else evaluate_in_workers(spec, plan, args.workers, torch_threads=args.torch_threads)
    )
    summary = summarise(results)
    label = f"{policy.config.mode}" + (f" w={policy.config.window}" if policy.config.window else "")
    print(markdown_table(summary, label))
    record = {
        "checkpoint": str(args.checkpoint),
        "model_id": policy.model_id,
        "simulator": SIMULATOR_VERSION,
        "mode": policy.config.mode,
        "window": policy.config.window,
        "steps_per_block": policy.config.steps_per_block,
        "noise_scale": policy.config.noise_scale,
        "continuity_actions": policy.config.continuity_actions,
        "plan": asdict(plan),
        "summary": summary,
        "episodes": [asdict(r) for r in results],
    }
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=2))
        print(f"wrote {args.json}")
    if args.card:
        from tacforcing.server.training.model_card import add_eval_record

        print(f"wrote {add_eval_record(args.checkpoint, record)}")
    return 0
