"""``docs/testbed.md``: the simulator's ceilings, every figure read from ``results/simulator/``.

The files come from ``bash experiments/simulator_sweep.sh`` (one per task and condition); a missing
file shows as "—", so the page says what has been measured and nothing else.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.record import RESULTS, dated_folder, load, table
from tacforcing.sim.spec import SIMULATOR_VERSION

FOLDER = RESULTS / "simulator"
TASKS = ["insert_peg", "lift_bar", "lift_can", "wipe_board"]
REFRESH = [
    ("step", "every step"),
    ("block", "every block (B = 5)"),
    ("10", "every 10 steps"),
    ("15", "every 15"),
    ("25", "every 25"),
    ("chunk", "chunk starts only (H = 50)"),
    ("never", "never"),
]
NOISE = [("1", "0"), ("2", "0"), ("0", "0.5"), ("0", "1"), ("2", "1")]
MISSING = "—"


def record(name: str, folder: Path = FOLDER) -> dict[str, Any] | None:
    """The sweep's record NAME, if it measured the current simulator (older versions are retired)."""
    path = folder / f"{name}.json"
    if not path.exists():
        return None
    r = load(path)[0]
    return r if r.get("simulator") == SIMULATOR_VERSION else None


def rate(name: str, key: str = "reactive", folder: Path = FOLDER) -> float | None:
    r = record(name, folder)
    return None if r is None or r.get(key) is None else float(r[key])


def show(value: float | None) -> str:
    """A success rate to the half point 200 episodes resolve (99.5 %, 100 %)."""
    return MISSING if value is None else f"{100 * value:.1f}".removesuffix(".0") + " %"


def latency_rows(folder: Path = FOLDER) -> list[list[str]]:
    rows = []
    for task in TASKS:
        cells = [show(rate(f"{task}_refresh_{r}", folder=folder)) for r, _ in REFRESH]
        block, chunk = (
            rate(f"{task}_refresh_block", folder=folder),
            rate(f"{task}_refresh_chunk", folder=folder),
        )
        gap = MISSING if block is None or chunk is None else f"{100 * (block - chunk):+.0f}"
        free = show(rate(f"{task}_touch_free", "best_touch_free", folder))
        rows.append([task, *cells, gap, free])
    return rows


def noise_rows(folder: Path = FOLDER) -> list[list[str]]:
    return [
        [task, show(rate(f"{task}_refresh_block", folder=folder))]
        + [show(rate(f"{task}_noise_grip{g}_arm{a}", folder=folder)) for g, a in NOISE]
        for task in TASKS
    ]


def reaction_rows(folder: Path = FOLDER) -> list[list[str]]:
    rows = []
    for task in TASKS:
        r = record(f"{task}_refresh_block", folder)
        if r is None:
            rows.append([task] + [MISSING] * 4)
            continue
        first = r["first_reaction_step"]
        spread = (
            " / ".join(f"{first[k]:.0f}" for k in ("min", "p10", "median", "p90", "max"))
            if "min" in first
            else MISSING
        )
        chunks = " · ".join(str(n) for n in first.get("by_chunk", []))
        rows.append([task, spread, chunks or MISSING, str(first["episodes_without"]), str(r["episodes"])])
    return rows


def leak_rows(folder: Path = FOLDER) -> list[list[str]]:
    """Per task and hidden state: touch-free R² on the touch-free plan's and on the expert replay's
    episodes, touch R²."""
    rows = []
    for task in TASKS:
        plan, expert = record(f"{task}_leak_probe", folder), record(f"{task}_leak_probe_replay", folder)
        if plan is None and expert is None:
            rows.append([task, MISSING, MISSING, MISSING, MISSING])
            continue
        for target in (plan or expert)["r2_best"]:
            cells = [
                MISSING if r is None else f"{r['r2_best'][target][key]:.2f}"
                for r, key in ((plan, "touch_free"), (expert, "touch_free"), (plan or expert, "touch"))
            ]
            rows.append([task, target, *cells])
    return rows


def summary_lines(folder: Path = FOLDER) -> list[str]:
    """The README's line: what streaming touch is worth to the reactive expert, task by task."""
    gaps = []
    for task in TASKS:
        block, chunk = (
            rate(f"{task}_refresh_block", folder=folder),
            rate(f"{task}_refresh_chunk", folder=folder),
        )
        if block is not None and chunk is not None:
            gaps.append(f"{task} {show(block)} vs {show(chunk)}")
    if not gaps:
        return []
    return [
        "- The rebuilt simulator's test bed: the reactive expert fed touch every block vs only at chunk starts, "
        f"{'; '.join(gaps)} of 200 episodes ([docs/testbed.md](docs/testbed.md), `bash experiments/simulator_sweep.sh`)."
    ]


def source(folder: Path) -> str:
    """The folder with the date of its newest committed file (a folder outside the repository: its path)."""
    try:
        return dated_folder(folder)
    except ValueError:
        return f"`{folder}`"


def touch_study_rows(folder: Path = FOLDER) -> list[list[str]]:
    rows = []
    for task in TASKS:
        r = record(f"{task}_touch_study", folder)
        if r is None:
            rows.append([task, MISSING, MISSING])
            continue
        rows.append([task, f"{r['r2']:.3f}", f"{r['boundaries_test']} ({r['reactions_test']})"])
    return rows


def intro(folder: Path) -> list[str]:
    return [
        "# The test bed: what touch is worth in the simulator",
        "",
        "Generated by `python -m experiments.pages` from the files of "
        f"`bash experiments/simulator_sweep.sh`: {source(folder)}. 200 test episodes per task and",
        "condition on seeds 2 000 000+ (used by no tuning); the touch-free search runs on its own seeds",
        "700 000+. These are the ceilings every learned arm is read against.",
    ]


LATENCY_TEXT = """## Information latency: the reactive expert reading touch only every R control steps

`python -m tacforcing.sim.expert_eval --task T --episodes 200 --seed0 2000000 --touch-refresh R`
(the expert reacts only when it reads; in between it holds its plan). The gap is what a policy
fed touch every block can gain over one fed touch only at chunk starts. Best touch-free: the best
plan of the expert's `touch_free_grid()` (constant grips, blind grip schedules, aims and wiggles),
chosen on 50 tuning episodes per plan."""

NOISE_TEXT = """## Precision envelope: zero-mean i.i.d. noise on the executed commands, touch every block

`--grip-noise-mm X` on every finger closure, `--arm-noise-mm Y` on every wrist-position channel,
drawn every control step from the episode's seed; the expert's own commands are untouched
(rotations are left alone: the demonstrations never rotate the wrists)."""

REACTION_TEXT = """## When touch matters: the expert's first reaction (touch every block)

Steps of the first block boundary at which touch changed the expert's next block: min / p10 /
median / p90 / max, and how many episodes had it in chunk 1 · 2 · 3 · 4."""

LEAK_TEXT = """## Leaks: can a policy without touch know what touch tells?

`python -m tacforcing.sim.leak_probe --task T [--rollout expert-replay]` (150 training, 50 held-out
episodes): held-out R² of the best of a ridge and an MLP probe predicting the decisive hidden state
at every block boundary from the pad summaries (touch) or from what a robot without touch reads: the
chunk-start images (32 px) and the proprioception at the boundary and the one before. The episodes'
commands carry nothing of their own hidden state: the touch-free nominal plan's, or the reactive
expert's commands of another seed replayed open loop (an expert's states: the object held, the grip
rising). The state probed is what decides the next block (`Task.probe_targets`): the mass poured in
so far, on the bar also its moment, and for the peg the side the socket lies on from the peg (what
its search needs). A task leaks above 0.2, over every boundary or over those where the state shows
in the contacts (`Task.revealed`: the fill has begun, the polish has begun to set, the peg presses on the rim); touch carries the
state from 0.8 over the latter. The wrist channels of
proprioception read the flange, before the compliant wrist mount (docs/simulator.md). The policies
of the ablation get the proprioception only at chunk starts."""

TOUCH_STUDY_TEXT = """## What touch carries of the expert's reactions

`python -m tacforcing.sim.touch_study --task T` (200 training, 100 held-out reactive episodes): R²
of the best of an MLP, ridge on quadratic features and kNN predicting the expert's correction of
its next block from the pad summaries, the proprioception and the step (goal: 0.8)."""


def sections(folder: Path) -> list[tuple[str, str]]:
    """(text, table) per section of the page, in reading order."""
    refresh = [label for _, label in REFRESH]
    noise = [f"grip {g} mm, arm {a} mm" for g, a in NOISE]
    return [
        (
            LATENCY_TEXT,
            table(["task", *refresh, "block − chunk (points)", "best touch-free"], latency_rows(folder)),
        ),
        (NOISE_TEXT, table(["task", "no noise", *noise], noise_rows(folder))),
        (
            REACTION_TEXT,
            table(
                ["task", "first reaction step", "episodes by chunk", "never reacted", "episodes"],
                reaction_rows(folder),
            ),
        ),
        (
            LEAK_TEXT,
            table(
                [
                    "task",
                    "hidden state",
                    "R² touch-free (touch-free plan)",
                    "R² touch-free (expert replay)",
                    "R² touch",
                ],
                leak_rows(folder),
            ),
        ),
        (
            TOUCH_STUDY_TEXT,
            table(["task", "R² (best)", "held-out boundaries (with a reaction)"], touch_study_rows(folder)),
        ),
    ]


CHECKPOINT_TEXT = """## The shipped checkpoint on the rebuilt tasks

Trained on the earlier version of the tasks (demonstrations `tacforcing-sim-demos/2`), it meets
instructions, timings and a socket it has never seen: its figures on the earlier tasks are retired."""


def checkpoint_evaluations(folder: Path = FOLDER) -> list[tuple[str, list[list[str]]]]:
    """Per `tacforcing eval --json` file: its command, and per task the success with its 95 % interval
    and the failures."""
    out = []
    for path in sorted(folder.glob("demo_checkpoint_eval_seed*.json")):
        record = load(path)
        if record.get("simulator") != SIMULATOR_VERSION:  # retired with its simulator version
            continue
        plan = record["plan"]
        command = (
            f"`tacforcing eval --checkpoint server/assets/demo_checkpoint --task all --episodes "
            f"{plan['episodes']} --seed0 {plan['seed0']}`"
        )
        rows = []
        for task, s in sorted(record["summary"].items()):
            lo, hi = s["ci95"]
            fails = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in sorted(s["failures"].items())) or "—"
            rows.append(
                [
                    task,
                    f"{show(s['success_rate'])} [{show(lo)}–{show(hi)}]",
                    f"{s['successes']}/{s['episodes']}",
                    fails,
                ]
            )
        out.append((command, rows))
    return out


def page(folder: Path = FOLDER) -> str:
    lines = intro(folder)
    for text, rows in sections(folder):
        lines += ["", text, "", rows]
    evaluations = checkpoint_evaluations(folder)
    if evaluations:
        lines += ["", CHECKPOINT_TEXT]
    for command, rows in evaluations:
        lines += [
            "",
            command + ":",
            "",
            table(["task", "success [95 % interval]", "successes", "failures"], rows),
        ]
    return "\n".join(lines) + "\n"
