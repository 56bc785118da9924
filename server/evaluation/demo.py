"""`tacforcing demo`: the shipped checkpoint behind a real gRPC server, simulated robots as clients.

Starts the server in this process on 127.0.0.1 (a free port), runs a few episodes of every task with
the robot client over gRPC, prints success and timings, and records the sessions to a Rerun file.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from tacforcing.server.assets import demo_checkpoint
from tacforcing.server.evaluation.options import EVAL_SEED0, NO_RECORDING, DemoOptions
from tacforcing.server.evaluation.report import markdown_table, summarise
from tacforcing.server.evaluation.rollout import EvalPlan, evaluate, load_policy, task_list
from tacforcing.sim.spec import SIMULATOR_VERSION

shipped_checkpoint = demo_checkpoint


def _percent(rate: float, interval: list[float]) -> str:
    return f"{100 * rate:.0f} % [{100 * interval[0]:.0f}–{100 * interval[1]:.0f}]"


def headline(summary: dict[str, dict], checkpoint: str | Path, model_id: str) -> str:
    """The demo's success with its 95 % interval, and the checkpoint's own evaluation beside it
    (its ``eval.json``): a few episodes show the system working, they do not measure it."""
    s = summary.get("all") or next(iter(summary.values()))
    line = (
        f"success {_percent(s['success_rate'], s['ci95'])} (95 % interval) over {s['episodes']} "
        "episodes: a demonstration, not a measurement"
    )
    path = Path(checkpoint) / "eval.json"
    records = json.loads(path.read_text()) if path.exists() else []
    records = [r for r in records if r.get("model_id") == model_id and "all" in r.get("summary", {})]
    current = [r for r in records if r.get("simulator") == SIMULATOR_VERSION]
    if current:
        best = max(current, key=lambda r: r["summary"]["all"]["episodes"])["summary"]["all"]
        line += f"; this checkpoint's evaluation: {_percent(best['success_rate'], best['ci95'])} of {best['episodes']} episodes (eval.json)"
    elif records:  # figures of an earlier version of the tasks would mislead: say so instead
        line += (
            "; this checkpoint's evaluations in eval.json were made on an earlier version of the simulator"
        )
    return line


def demo_command(args: DemoOptions) -> int:
    """Serve the checkpoint in this process, run the episodes, print success and timings; 0 on success."""
    checkpoint = args.checkpoint or shipped_checkpoint()
    policy = load_policy(str(checkpoint), args.device)
    cfg = policy.config
    print(
        f"TacForcing demo — checkpoint {checkpoint} (model {policy.model_id}, mode {cfg.mode}, "
        f"K={cfg.num_blocks} B={cfg.block_size} S={cfg.steps_per_block}), transport {args.transport}"
    )
    viz = None
    if args.rerun != NO_RECORDING:
        from tacforcing.client.viz import SessionViz

        viz = SessionViz(save=args.rerun)
    tasks = task_list(args.task)
    t0 = time.perf_counter()
    try:
        results = evaluate(
            policy,
            EvalPlan(tasks, args.episodes, EVAL_SEED0, args.transport),
            observer_for=viz.episode if viz else None,  # each episode its own tree and tab
        )
    finally:
        if viz:
            viz.close()
    wall = time.perf_counter() - t0
    summary = summarise(results)
    print(markdown_table(summary, cfg.mode))
    print(headline(summary, checkpoint, policy.model_id))
    steps = sum(r.steps for r in results)
    print(
        f"{len(results)} episodes, {steps} control steps in {wall:.1f} s "
        f"({steps / cfg.control_hz / wall:.1f}× real time, including the network round trips)"
    )
    if viz:
        viewer = Path(sys.executable).parent / "rerun"
        print(
            f"Rerun recording: {Path(args.rerun).resolve()} — open it with `{viewer} {Path(args.rerun).resolve()}`"
        )
    return 0
