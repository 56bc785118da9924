"""``docs/results.md``: the ablation, the shipped checkpoint's evaluations, offline metrics and the
simulator's expert study, every figure read from the committed files under ``results/``."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import Any

from experiments import testbed_page
from experiments.ablation_report import PAIRS, ablation_table, differences_table, load_runs
from experiments.ablation_stats import paired_difference
from experiments.record import RESULTS, dated, dated_folder, interval, load, pct, points, table

TASKS = ["insert_peg", "lift_bar", "lift_can", "wipe_board"]

# (what the difference asks, arm, against): the ablation's questions, in the order a reader asks them
QUESTIONS = [
    ("touch of any kind", "fixed_tactile", "base"),
    ("refreshing touch within the chunk", "no_eata", "fixed_tactile"),
    ("EATA's mask over refreshed touch", "tacforcing", "no_eata"),
    ("the paper's method over no touch", "tacforcing", "base"),
    ("a schedule window w = 5 over the paper's w = K", "tacforcing_w5", "tacforcing"),
    ("strict isolation over EATA", "tacforcing_strict", "tacforcing"),
    ("chunk-start continuity C = 5 (TacForcing)", "tacforcing_c5", "tacforcing_c0"),
]
# the README's lines: touch at all, the method over no touch, EATA over refreshed touch
HEADLINE = [QUESTIONS[0], QUESTIONS[3], QUESTIONS[2]]

PROTOCOL = """Every arm under one protocol: the same 200 expert demonstrations (`tacforcing collect --task all
--episodes 50 --out data/demos32v2 --image-size 32 --seed 0`), the `small` preset, K = 10 blocks of
B = 5 actions with S = 2 steps per block (N = 20 expert evaluations per chunk for every arm), 6 000
AdamW steps of batch 64, progress p = u² (`--progress-power 2`), block-aligned chunk starts
(`--start-stride 5`), 100 closed-loop episodes per task on the test seeds 300 000+ (the same for every
arm, so differences are paired), training seeds 0, 1, 2. Arms: the paper's four (`base`,
`fixed_tactile`, `no_eata`, `tacforcing`), `tacforcing_strict` (`--strict-isolation`),
`tacforcing_w5` (`--window 5`, chosen against w = K on validation seeds 200 000+), the `_la` sweep
(`--last-action-input`), `_rel` (`--relative-actions`) and `_c0` / `_c5` (the same checkpoints sampled
with `--continuity-actions 0` / `5`). Every stage: `bash experiments/ablation.sh
collect|train|eval|continuity|report` (resumable from what is committed)."""


@cache
def _difference(arm: str, other: str) -> dict[str, Any]:
    runs = load_runs(RESULTS / "runs")
    return paired_difference(runs[arm], runs[other])


def questions(runs: dict[str, list[dict]]) -> list[str]:
    """One line per question of the ablation with the paired difference that answers it."""
    lines = []
    for question, arm, other in QUESTIONS:
        if arm in runs and other in runs:
            lines.append(f"- {question}: `{arm}` − `{other}` {points(_difference(arm, other))}")
    return lines


def ablation_section() -> str:
    root = RESULTS / "runs"
    runs = load_runs(root)
    return "\n\n".join(
        [
            "## The ablation in the simulator",
            PROTOCOL,
            "Closed-loop success %, pooled over training seeds with 95 % Wilson intervals (each seed's "
            f"figure in brackets), from {dated_folder(root)}; differences resample the shared training "
            "seeds and the test episodes together (paired bootstrap):",
            ablation_table(root),
            differences_table(runs, PAIRS),
            "What the differences say, question by question:\n\n" + "\n".join(questions(runs)),
            "![success by arm](../results/ablation.png)\n\n![chunk-start continuity](../results/continuity.png)\n\n"
            "(`python -m experiments.ablation_plot results/runs results/ablation.png` and, with the glob "
            "`'*_c[0-9]*'`, `results/continuity.png`.)",
        ]
    )


@cache
def checkpoint_folders() -> dict[str, str]:
    """Model id -> the committed folder that holds that model now (a record names the folder it was
    evaluated from, which may since hold another model)."""
    from tacforcing.server.model.checkpoint import model_id

    folders = [RESULTS.parent / "server/assets/demo_checkpoint", *sorted((RESULTS / "checkpoints").iterdir())]
    return {
        model_id(f): f.relative_to(RESULTS.parent).as_posix() for f in folders if (f / "config.json").exists()
    }


def _eval_command(path: Path, record: dict[str, Any]) -> str:
    seed0 = re.search(r"seed(\d+)", path.name)
    c = record.get("continuity_actions") or 0
    flags = f" --seed0 {seed0.group(1)}" if seed0 else ""
    flags += f" --continuity-actions {c}" if c else ""
    episodes = record["summary"][TASKS[0]]["episodes"]
    folder = checkpoint_folders().get(record["model_id"], f"MODEL_{record['model_id']}")
    return f"`tacforcing eval --checkpoint {folder} --task all --episodes {episodes}{flags}`"


def evaluation_rows(paths: list[Path]) -> list[list[str]]:
    rows = []
    for path in paths:
        record = load(path)
        s = record["summary"]
        cells = [pct(s[t]["success_rate"]) for t in TASKS]
        total = f"**{pct(s['all']['success_rate'])}** {interval(*s['all']['ci95'])}"
        rows.append([_eval_command(path, record), dated(path), *cells, total])
    return rows


def shipped_section() -> str:
    paths = sorted(RESULTS.glob("demo_checkpoint_eval_seed*.json"))
    header = ["command", "record", *TASKS, "all [95 %]"]
    return (
        "## The shipped checkpoint\n\n`server/assets/demo_checkpoint` is the ablation's `no_eata` seed-0 run "
        "sampled with chunk-start continuity C = 5 (its model card in that folder says how it was chosen). "
        "Closed-loop success on fresh seeds, beside the ablation's TacForcing seed-0 checkpoint on the same seeds:\n\n"
        + table(header, evaluation_rows(paths))
    )


def offline_rows(path: Path) -> list[list[str]]:
    record = load(path)
    rows = []
    for task, m in record["tasks"].items():
        swap = " / ".join(f"{m['swap_sensitivity_per_block'][k]:.4f}" for k in (1, 4, 9))
        rows.append(
            [
                record["mode"],
                task,
                f"{m['error_reaction_blocks']:.4f}",
                f"{m['error_other_blocks']:.4f}",
                str(m["reaction_blocks"]),
                swap,
                *expert_columns(m),
            ]
        )
    return rows


def _steps(value: float | None) -> str:
    return "–" if value is None else f"{value:g}"


def expert_columns(m: dict[str, Any]) -> list[str]:
    """The expert beside the policy (records written before offline metrics measured it: dashes)."""
    expert, reaction = m.get("expert_swap_sensitivity_per_block"), m.get("reaction") or {}
    if expert is None or not reaction.get("onsets"):
        return ["–"] * 4
    ratio = m.get("swap_ratio")
    latency = reaction["expert_latency_steps_median"], reaction["policy_latency_steps_median"]
    return [
        f"{sum(expert[1:]) / len(expert[1:]):.4f}" + ("" if ratio is None else f" ({ratio:.2f})"),
        f"{reaction['onsets']}: {_steps(latency[0])} / {_steps(latency[1])}",
        f"{reaction['policy_reacted_fraction']:.2f}",
        f"{reaction['policy_gain_mean']:+.2f}",
    ]


def offline_section() -> str:
    folder = RESULTS / "offline"
    rows = [row for path in sorted(folder.glob("*.json")) for row in offline_rows(path)]
    header = [
        "arm",
        "task",
        "error, blocks with an expert reaction",
        "error, other blocks",
        "reaction blocks",
        "touch swap: mean \\|Δ action\\| of blocks 2 / 5 / 10",
        "the expert's own swap over blocks 2–K (the policy's ÷ the expert's)",
        "reaction onsets: median latency expert / policy (steps)",
        "policy reached half the expert's response",
        "policy gain onto the expert's reaction",
    ]
    return (
        "## Offline metrics of the seed-0 checkpoints\n\n`python -m experiments.offline_metrics "
        "results/checkpoints/<arm> --episodes 10 --json results/offline/offline-<arm>-s0.json`, from "
        f"{dated_folder(folder)}: streaming replayed on held-out expert episodes (seeds 400 000+) with the "
        "expert's recorded touch, MSE in normalised action units; the swap replaces the touch from block 2 "
        "on with another episode's (a policy blind to touch reads 0). The expert beside it: its plan "
        "state replayed from each chunk start on the same touch and the same swap; at each onset of an "
        "expert reaction inside a chunk, the steps until each actor's commands move half the expert's "
        "response in that block away from what they command with the touch held at its pre-onset frame "
        "(– : never within the chunk), and the policy's least-squares gain onto the expert's change "
        "(1 = the expert's reaction, 0 = none; [imitation](imitation.md#diagnostics)).\n\n"
        + table(header, rows)
    )


def _failures(counts: dict[str, int]) -> str:
    return ", ".join(f"{name} {n}" for name, n in sorted(counts.items(), key=lambda kv: -kv[1])) or "—"


def simulator_section() -> str:
    experts, touch = RESULTS / "expert_eval.json", RESULTS / "touch_study.json"
    rows = [
        [
            e["task"],
            pct(e["reactive"]),
            pct(e["best_touch_free"]),
            f"{100 * (e['reactive'] - e['best_touch_free']):+.0f}",
            _failures(e["touch_free_failures"]),
            _failures(e["reactive_failures"]),
        ]
        for e in load(experts)
    ]
    header = [
        "task",
        "reactive expert",
        "best touch-free plan",
        "gap (points)",
        "touch-free failures",
        "expert failures",
    ]
    r2 = table(
        ["task", "held-out R² (touch → the expert's correction)"],
        [[t["task"], f"{t['r2']:.2f}"] for t in load(touch)],
    )
    return (
        "## Touch matters in the simulator's tasks\n\n`python -m tacforcing.sim.expert_eval --episodes 100 "
        f"--seed0 900000 --tune-episodes 50 --json results/expert_eval.json`, {dated(experts)}: the "
        "scripted expert reacting to touch against the best plan tuned without it (tuned on seeds 700 000+).\n\n"
        + table(header, rows)
        + f"\n\n`python -m tacforcing.sim.touch_study --json results/touch_study.json`, {dated(touch)}: "
        "how well touch at a block boundary predicts the expert's next-block correction.\n\n" + r2
    )


def summary_lines() -> list[str]:
    """The README's few lines: the shipped model's success and the ablation's headline."""
    runs = load_runs(RESULTS / "runs")
    lines = []
    for path in sorted(
        p for p in RESULTS.glob("demo_checkpoint_eval_seed*.json") if re.search(r"seed\d+\.json$", p.name)
    ):
        record = load(path)
        s = record["summary"]["all"]
        lines.append(
            f"- The shipped checkpoint: **{pct(s['success_rate'])}** {interval(*s['ci95'])} of "
            f"{s['episodes']} fresh episodes over the earlier version of the four tasks ({_eval_command(path, record)})."
        )
    for question, arm, other in HEADLINE:
        if arm in runs and other in runs:
            d = _difference(arm, other)
            lines.append(
                f"- Ablation on the earlier tasks, {question}: `{arm}` − `{other}` {points(d)} "
                "(`bash experiments/ablation.sh report`)."
            )
    return lines + testbed_page.summary_lines()


def page() -> str:
    head = (
        "# Results\n\nGenerated by `python -m experiments.pages` from the committed files under "
        "`results/` (each named with the date it was committed); edit the generator, not this page."
    )
    sections = [head, shipped_section(), ablation_section(), offline_section(), simulator_section()]
    return "\n\n".join(sections) + "\n"
