"""Where in the chunk closed-loop failures happen: on a new chunk's first block, or inside a chunk.

    python -m experiments.failure_timing EVAL.json [EVAL.json ...] [--horizon 50] [--block 5] [--pool]

An episode of a ``tacforcing eval --json`` summary that failed at step ``s`` (its ``steps``: the
failing action was action s − 1) failed on the first block of a chunk when (s − 1) mod H < B and
s − 1 ≥ H (the episode's first chunk starts from rest, so only later chunks count). A policy whose
chunk starts lose what the previous chunk held — a grip, a press — fails there far more often than
the block's share of the steps, B / H.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments.ablation_report import run_name
from tacforcing.sim.spec import BLOCK, HORIZON  # the simulator's chunk, as the ablation trained it


def at_chunk_start(steps: int, horizon: int, block: int) -> bool:
    """The failing action (index steps − 1) is in the first block of the episode's second or later chunk."""
    action = steps - 1
    return action >= horizon and action % horizon < block


def failure_timing(episodes: list[dict[str, Any]], horizon: int, block: int) -> dict[str, dict[str, Any]]:
    """Per task: episodes, failures, and failures by cause on a later chunk's first block vs elsewhere."""
    out: dict[str, dict[str, Any]] = {}
    for ep in episodes:
        row = out.setdefault(
            ep["task"], {"episodes": 0, "failures": 0, "chunk_start": Counter(), "elsewhere": Counter()}
        )
        row["episodes"] += 1
        if ep["success"]:
            continue
        row["failures"] += 1
        where = "chunk_start" if at_chunk_start(int(ep["steps"]), horizon, block) else "elsewhere"
        row[where][ep["failure"] or "unknown"] += 1
    return {
        t: {**r, "chunk_start": dict(r["chunk_start"]), "elsewhere": dict(r["elsewhere"])}
        for t, r in sorted(out.items())
    }


def format_table(result: dict[str, dict[str, dict[str, Any]]]) -> str:
    lines = [
        "| eval | task | episodes | failures | on a later chunk's first block | elsewhere |",
        "|---|---|---|---|---|---|",
    ]
    for name, tasks in result.items():
        for task, r in tasks.items():
            start = sum(r["chunk_start"].values())
            causes = ", ".join(f"{k} {v}" for k, v in sorted(r["chunk_start"].items())) or "-"
            lines.append(
                f"| {name} | {task} | {r['episodes']} | {r['failures']} | {start} ({causes}) | "
                f"{sum(r['elsewhere'].values())} |"
            )
    return "\n".join(lines)


def pooled_by_config(result: dict[str, dict[str, dict[str, Any]]]) -> dict[str, dict[str, dict[str, Any]]]:
    """``eval-<config>-s<seed>.json`` results summed over seeds, one entry per configuration."""
    pooled: dict[str, dict[str, dict[str, Any]]] = {}
    for name, tasks in result.items():
        config = run_name(name)[0]
        into = pooled.setdefault(config, {})
        for task, r in tasks.items():
            row = into.setdefault(
                task, {"episodes": 0, "failures": 0, "chunk_start": Counter(), "elsewhere": Counter()}
            )
            row["episodes"] += r["episodes"]
            row["failures"] += r["failures"]
            row["chunk_start"].update(r["chunk_start"])
            row["elsewhere"].update(r["elsewhere"])
    return {
        c: {
            t: {**r, "chunk_start": dict(r["chunk_start"]), "elsewhere": dict(r["elsewhere"])}
            for t, r in tasks.items()
        }
        for c, tasks in pooled.items()
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("evals", nargs="+", type=Path, help="tacforcing eval --json summaries")
    parser.add_argument("--horizon", type=int, default=HORIZON, help="H, actions per chunk")
    parser.add_argument("--block", type=int, default=BLOCK, help="B, actions per block")
    parser.add_argument("--json", type=Path, help="write the counts here")
    parser.add_argument("--pool", action="store_true", help="sum eval-<config>-s<seed>.json files over seeds")
    args = parser.parse_args(argv)
    result = {
        p.name: failure_timing(json.loads(p.read_text())["episodes"], args.horizon, args.block)
        for p in args.evals
    }
    if args.pool:
        result = pooled_by_config(result)
    print(format_table(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
