"""Collect ``eval-<config>-s<seed>.json`` files into the ablation table (one row per configuration).

    python -m experiments.ablation_report results/runs

Per task: success % pooled over seeds (with the 95 % Wilson interval of the pooled episodes) and,
where there are several seeds, the per-seed rates; the average column is the mean over tasks.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

from tacforcing.server.evaluation.report import wilson_interval

ORDER = ["base", "fixed_tactile", "no_eata", "tacforcing"]
# the later sweeps: the same four arms reading the last commanded action (_la), and writing actions
# as offsets from it (_rel)
# and the continuity study: the paper arms' checkpoints sampled with chunk-start continuity C
ORDER += ["tacforcing_strict", "tacforcing_w5"] + [
    f"{arm}{sweep}" for sweep in ("_la", "_rel", "_c0", "_c5") for arm in ORDER
]


def run_name(file_name: str) -> tuple[str, int]:
    """(configuration, training seed) of an ``eval-<config>-s<seed>.json`` file name."""
    config, seed = Path(file_name).stem.removeprefix("eval-").rsplit("-s", 1)
    return config, int(seed)


def load_runs(root: Path) -> dict[str, list[dict]]:
    """``eval-<name>-s<seed>.json`` files under root, by configuration name (each tagged train_seed)."""
    runs: dict[str, list[dict]] = defaultdict(list)
    for path in sorted(root.glob("eval-*.json")):
        data = json.loads(path.read_text())
        name, data["train_seed"] = run_name(path.name)
        runs[name].append(data)
    return runs


def differences_table(runs: dict[str, list[dict]], pairs: list[tuple[str, str]]) -> str:
    """Paired differences of the average success (points), 95 % bootstrap interval, per seed."""
    from experiments.ablation_stats import paired_difference

    lines = [
        "| difference | points | 95 % paired bootstrap | shared seeds | per seed |",
        "|---|---|---|---|---|",
    ]
    for a, b in pairs:
        if a not in runs or b not in runs:
            continue
        d = paired_difference(runs[a], runs[b])
        per_seed = "/".join(f"{100 * v:+.0f}" for v in d["per_seed"].values())
        lo, hi = d["ci95"]
        lines.append(
            f"| {a} − {b} | {100 * d['difference']:+.1f} | [{100 * lo:+.1f}, {100 * hi:+.1f}] "
            f"| {len(d['per_seed'])} | {per_seed} |"
        )
    return "\n".join(lines)


def _cell(runs: list[dict], task: str) -> tuple[str, float]:
    wins = sum(r["summary"][task]["successes"] for r in runs)
    n = sum(r["summary"][task]["episodes"] for r in runs)
    lo, hi = wilson_interval(wins, n)
    text = f"{100 * wins / n:.0f} [{100 * lo:.0f}–{100 * hi:.0f}]"
    if len(runs) > 1:
        text += " (" + "/".join(f"{100 * r['summary'][task]['success_rate']:.0f}" for r in runs) + ")"
    return text, wins / n


def best_window(root: Path) -> str | None:
    """The schedule (a windowed run, or the paper's w = K ``tacforcing``) with the highest pooled
    success on the validation seeds (``root/val``)."""
    val = load_runs(root / "val") if (root / "val").is_dir() else {}
    scores = {
        name: sum(r["summary"]["all"]["successes"] for r in rs)
        / sum(r["summary"]["all"]["episodes"] for r in rs)
        for name, rs in val.items()
        if "_w" in name or name == "tacforcing"
    }
    return max(sorted(scores), key=scores.get) if scores else None


def ablation_table(root: Path) -> str:
    runs = load_runs(root)
    if not runs:
        raise SystemExit(f"no eval-*.json under {root}")
    chosen = best_window(root)
    if chosen in runs and chosen != "tacforcing":  # the window picked on validation seeds, on the test seeds
        runs[f"{chosen} (chosen on validation)"] = runs.pop(chosen)
    tasks = [t for t in next(iter(runs.values()))[0]["summary"] if t != "all"]
    names = sorted(runs, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    lines = [
        "| configuration | seeds | " + " | ".join(tasks) + " | average |",
        "|---|---|" + "---|" * (len(tasks) + 1),
    ]
    for name in names:
        cells = [_cell(runs[name], t) for t in tasks]
        avg = 100 * sum(rate for _, rate in cells) / len(cells)
        lines.append(f"| {name} | {len(runs[name])} | " + " | ".join(c for c, _ in cells) + f" | {avg:.0f} |")
    return "\n".join(lines)


PAIRS = [
    ("tacforcing", "base"),
    ("tacforcing", "no_eata"),
    ("tacforcing", "fixed_tactile"),
    ("no_eata", "fixed_tactile"),
    ("fixed_tactile", "base"),
    ("tacforcing_strict", "tacforcing"),
    ("tacforcing_w5", "tacforcing"),  # the window study: w = 5 against the paper's w = K
    ("tacforcing_w5", "base"),
    ("tacforcing_la", "base_la"),
    ("tacforcing_la", "no_eata_la"),
    ("tacforcing_la", "fixed_tactile_la"),
    ("fixed_tactile_la", "base_la"),
    ("tacforcing_la", "tacforcing"),
    ("base_la", "base"),
    ("tacforcing_rel", "base_rel"),
    ("tacforcing_rel", "no_eata_rel"),
    ("tacforcing_rel", "fixed_tactile_rel"),
    ("fixed_tactile_rel", "base_rel"),
    ("tacforcing_rel", "tacforcing"),
    ("base_rel", "base"),
    ("tacforcing_c5", "base_c5"),
    ("tacforcing_c5", "no_eata_c5"),
    ("tacforcing_c5", "fixed_tactile_c5"),
    ("fixed_tactile_c5", "base_c5"),
    ("base_c5", "base_c0"),
    ("fixed_tactile_c5", "fixed_tactile_c0"),
    ("no_eata_c5", "no_eata_c0"),
    ("tacforcing_c5", "tacforcing_c0"),
]


def main(argv: list[str] | None = None) -> None:
    """``python -m experiments.ablation_report ROOT``: table.md (success table and paired
    differences) and, beside the eval files' folder, ablation.json (the records). The results page
    shows the same tables (``python -m experiments.pages``)."""
    import argparse

    from experiments.ablation_stats import records

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("root", nargs="?", default="results/runs")
    args = parser.parse_args(argv)
    root = Path(args.root)
    table = ablation_table(root) + "\n\n" + differences_table(load_runs(root), PAIRS)
    (root / "table.md").write_text(table + "\n")
    (root.parent / "ablation.json").write_text(json.dumps(records(load_runs(root)), indent=1) + "\n")
    print(table)


if __name__ == "__main__":
    main()
