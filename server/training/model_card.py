"""The model card: ``README.md`` in every checkpoint folder — what it is, what data and which command
made it, how it scored (per task, 95 % intervals) where an evaluation was recorded, and its limits.

Made from the folder's own files: ``config.json``, ``meta.json`` (the trainer's options and data) and
``eval.json`` (records in the ``tacforcing eval --json`` format, added by ``tacforcing eval --card``).
Regenerate a card by hand: ``python -m tacforcing.server.training.model_card DIR [--eval FILE ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tacforcing.server.model.checkpoint import CONFIG, META, find_checkpoint, model_id

CARD, EVALS = "README.md", "eval.json"


def train_command(options: dict[str, Any]) -> str:
    """The ``tacforcing train`` line of ``options`` (a saved TrainOptions): flags that differ from
    today's defaults, plus ``--data`` and ``--out``."""
    from tacforcing.client.options import flag
    from tacforcing.server.training.options import TrainOptions

    parts = ["tacforcing train"]
    for f in dataclasses.fields(TrainOptions):
        if f.name not in options:
            continue
        value, default = options[f.name], f.default
        if f.name not in ("data", "out") and value == default:
            continue
        if isinstance(value, bool):
            parts.append(flag(f) if value else "--no-" + flag(f)[2:])
        elif value is not None:
            parts.append(f"{flag(f)} {value}")
    return " ".join(parts)


def _records(folder: Path) -> list[dict[str, Any]]:
    path = folder / EVALS
    if not path.exists():
        return []
    data = json.loads(path.read_text())
    return data if isinstance(data, list) else [data]


def add_eval_record(directory: str | Path, record: dict[str, Any], source: str | None = None) -> Path:
    """Keep ``record`` (one ``tacforcing eval --json`` record of this checkpoint; ``source``: the file
    it came from) in ``eval.json``, replacing an earlier one of the same plan, and rewrite the card."""
    folder = find_checkpoint(directory)
    if record.get("model_id") != model_id(folder):
        raise ValueError(
            f"evaluation of model {record.get('model_id')!r}, this checkpoint is {model_id(folder)!r}"
        )
    kept = [r for r in _records(folder) if r.get("plan") != record.get("plan")]
    slim = {k: v for k, v in record.items() if k != "episodes"}  # the summary, not every episode
    if source:
        slim["source"] = source
    (folder / EVALS).write_text(json.dumps([*kept, slim], indent=1) + "\n")
    return write_model_card(folder)


def _eval_section(folder: Path, records: Sequence[dict[str, Any]]) -> list[str]:
    ours = [r for r in records if r.get("model_id") == model_id(folder)]
    if not ours:
        return [
            "No evaluation is recorded with this checkpoint. Measure one (and add it to this card):",
            "",
            f"    tacforcing eval --checkpoint {folder} --task all --episodes 100 --card",
        ]
    lines: list[str] = []
    for r in ours:
        plan = r.get("plan", {})
        lines += [
            f"`tacforcing eval --checkpoint DIR --task all --episodes {plan.get('episodes')} "
            f"--seed0 {plan.get('seed0')} --transport {plan.get('transport')}` "
            f"(closed loop in the simulator; seeds {plan.get('seed0')}…, disjoint from the demonstrations'"
            + (f"; record `{r['source']}`" if r.get("source") else "")
            + "):",
            "",
            "| task | success | 95 % interval (Wilson) | failures |",
            "|---|---|---|---|",
        ]
        for task, s in r.get("summary", {}).items():
            fails = ", ".join(f"{k} {v}" for k, v in sorted(s.get("failures", {}).items())) or "—"
            lo, hi = s["ci95"]
            lines.append(
                f"| {task} | {100 * s['success_rate']:.0f} % ({s['successes']}/{s['episodes']}) | "
                f"{100 * lo:.0f}–{100 * hi:.0f} % | {fails} |"
            )
        lines.append("")
    return lines


def _data_section(meta: dict[str, Any]) -> list[str]:
    options = meta.get("train_options", {})
    data = meta.get("data", {})
    lines = [
        f"Demonstrations: `{options.get('data', '?')}` (scripted experts in the simulator, `tacforcing collect`)."
    ]
    if data.get("tasks"):
        per_task = ", ".join(f"{t} {n}" for t, n in sorted(data["tasks"].items()))
        lines.append(f"Successful episodes used: {data.get('episodes')} ({per_task}).")
    lines += ["", "Made by:", ""]
    commands = meta.get("produced_by") or ([train_command(options)] if options else [])
    lines += [f"    {c}" for c in commands] or ["    (not recorded)"]
    if "step" in meta:
        lines += ["", f"Optimiser steps: {meta['step']} (EMA weights)."]
    return lines


def _truncated_tasks(limit: int) -> str:
    """ "; lift_can's instruction (79 bytes) is cut to LIMIT" for our tasks whose instruction is longer."""
    from tacforcing.sim.registry import task_classes  # light: numpy only

    long = {
        t: len(c.instruction.encode())
        for t, c in task_classes().items()
        if len(c.instruction.encode()) > limit
    }
    if not long:
        return ""
    named = ", ".join(f"{t} ({n} bytes)" for t, n in sorted(long.items()))
    return f" Instructions of our own tasks longer than that are cut to {limit} bytes, in training and serving alike: {named}."


def _limits(config: dict[str, Any]) -> list[str]:
    h, w = config["image_size"]
    return [
        f"- Trained and evaluated only in TacForcing's MuJoCo simulator: cameras {', '.join(config['cameras'])} "
        f"at {h}×{w} px, proprio ({config['proprio_dim']},), actions ({config['action_dim']},) at "
        f"{config['control_hz']:g} Hz, touch ({config['num_fingertips']}, {config['tactile_channels']}, "
        f"{config['tactile_size'][0]}, {config['tactile_size'][1]}). A real robot needs its own "
        "demonstrations; the client refuses a robot whose shapes differ.",
        f"- Instructions: up to {config['max_instruction_bytes']} UTF-8 bytes, byte-level (no tokenizer); it "
        "knows only the instructions of its training tasks. The server refuses a longer one; the client "
        "truncates it with a warning." + _truncated_tasks(config["max_instruction_bytes"]),
        *(
            [
                "- It starts each chunk from the robot's commanded target (`StartChunk.last_action`; the "
                "server falls back to the last action it sent the session): a client that refuses a block "
                "and holds must send the target it holds."
            ]
            if config.get("last_action_input")
            else []
        ),
        "- A small from-scratch context encoder (no pretrained vision-language model): it does not follow "
        "new instructions or scenes.",
        "- Success rates above are simulator episodes with the hidden physics of each task; they say "
        "nothing about hardware.",
    ]


def model_card(directory: str | Path, records: Sequence[dict[str, Any]] = ()) -> str:
    """The card's markdown for the checkpoint in ``directory`` (with its ``eval.json`` and ``records``)."""
    folder = find_checkpoint(directory)
    config = json.loads((folder / CONFIG).read_text())
    meta = json.loads((folder / META).read_text()) if (folder / META).exists() else {}
    window = config.get("window") or config["num_blocks"]
    lines = [
        f"# TacForcing policy `{model_id(folder)}` ({config['mode']})",
        "",
        "A streaming flow-matching action expert with execution-time tactile feedback for TacForcing's "
        f"dual-hand simulator: mode `{config['mode']}`, K = {config['num_blocks']} blocks of "
        f"B = {config['block_size']} actions, S = {config['steps_per_block']} steps per block, window "
        f"{window}, d_model {config['d_model']}, {config['expert_layers']} expert layers"
        + (
            f"; each chunk's first {config['continuity_actions']} actions are pulled toward the robot's "
            "last commanded action (chunk-start continuity)."
            if config.get("continuity_actions")
            else "."
        ),
        "",
        "## Use it",
        "",
        "    from tacforcing.server.model import TacForcingPolicy",
        f'    policy = TacForcingPolicy.from_pretrained("{folder}")',
        "",
        f"    tacforcing serve --checkpoint {folder}     # robots connect over gRPC / ZeroMQ",
        "",
        "## Data and command",
        "",
        *_data_section(meta),
        "",
        "## Evaluation",
        "",
        *_eval_section(folder, [*_records(folder), *records]),
        "",
        "## Limits",
        "",
        *_limits(config),
        "",
    ]
    return "\n".join(lines)


def write_model_card(directory: str | Path, records: Sequence[dict[str, Any]] = ()) -> Path:
    """Write ``README.md`` into the checkpoint folder; its path."""
    folder = find_checkpoint(directory)
    path = folder / CARD
    path.write_text(model_card(folder, records))
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write a checkpoint's model card (README.md)")
    parser.add_argument("checkpoint")
    parser.add_argument("--eval", nargs="*", default=[], help="tacforcing eval --json records to include")
    args = parser.parse_args(argv)
    for path in args.eval:
        add_eval_record(args.checkpoint, json.loads(Path(path).read_text()), source=path)
    print(write_model_card(args.checkpoint))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
