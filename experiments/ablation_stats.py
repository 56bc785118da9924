"""The ablation's results file and its paired statistics.

* ``slim(eval_json, meta_json)`` — what we commit per (configuration, training seed): the summary, every
  episode's (task, seed, success, failure) and the training steps; small enough for git.
* ``records(runs)`` — ``results/ablation.json``: one record per (config, seed, task).
* ``paired_difference(a, b)`` — success of configuration a minus b, averaged over tasks, with a 95 %
  interval from a paired bootstrap: training seeds are resampled (with replacement, the same draws for
  both arms where they share seed numbers), and within each task the test episodes are resampled by
  index — every arm ran the same test seeds, so episode i is the same scene for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def slim(evaluation: dict[str, Any], meta: dict[str, Any] | None) -> dict[str, Any]:
    keep = ("task", "seed", "success", "failure", "steps")
    return {
        "checkpoint": evaluation.get("checkpoint"),
        "model_id": evaluation.get("model_id"),
        "mode": evaluation.get("mode"),
        "window": evaluation.get("window"),
        "steps_per_block": evaluation.get("steps_per_block"),  # the sampler's settings, where recorded
        "noise_scale": evaluation.get("noise_scale"),
        "continuity_actions": evaluation.get("continuity_actions"),
        "plan": evaluation.get("plan"),
        "train_steps": (meta or {}).get("step"),
        "train_options": (meta or {}).get("train_options"),
        "summary": {
            t: {k: v for k, v in s.items() if k != "rtt_ms"} for t, s in evaluation["summary"].items()
        },
        "episodes": [{k: e[k] for k in keep if k in e} for e in evaluation["episodes"]],
    }


def records(runs: dict[str, list[dict]]) -> list[dict[str, Any]]:
    """One record per (configuration, training seed, task), the README table's source."""
    out = []
    for name, evals in sorted(runs.items()):
        for ev in sorted(evals, key=lambda e: e.get("train_seed", 0)):
            for task, s in ev["summary"].items():
                if task == "all":
                    continue
                out.append(
                    {
                        "config": name,
                        "seed": ev.get("train_seed", 0),
                        "task": task,
                        "episodes": s["episodes"],
                        "successes": s["successes"],
                        "test_seed0": ev["plan"]["seed0"],
                        "steps": ev.get("train_steps"),
                    }
                )
    return out


def outcome_table(evals: list[dict]) -> dict[int, dict[str, np.ndarray]]:
    """train seed → task → successes (0/1) ordered by test seed."""
    table: dict[int, dict[str, np.ndarray]] = {}
    for ev in evals:
        by_task: dict[str, list[tuple[int, bool]]] = {}
        for e in ev["episodes"]:
            by_task.setdefault(e["task"], []).append((e["seed"], e["success"]))
        table[ev.get("train_seed", 0)] = {
            t: np.array([s for _, s in sorted(rows)], dtype=float) for t, rows in by_task.items()
        }
    return table


def _bootstrap(
    ta: dict,
    tb: dict,
    shared: list[int],
    tasks: list[str],
    n_eps: dict[str, int],
    draws: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """The difference of every bootstrap draw: the draws in the order a loop over them takes them
    (seeds, then each task's episodes), the means over all draws at once."""
    picks, idx = [], {t: [] for t in tasks}
    for _ in range(draws):
        picks.append([shared.index(s) for s in rng.choice(shared, len(shared))])
        for t in tasks:
            idx[t].append(rng.integers(0, n_eps[t], n_eps[t]))
    rows = np.array(picks)[:, :, None]
    per_task = []
    for t in tasks:
        cols = np.array(idx[t])[:, None, :]
        means = [
            np.stack([x[s][t][: n_eps[t]] for s in shared])[rows, cols].mean(axis=2).mean(axis=1)
            for x in (ta, tb)
        ]
        per_task.append(means[0] - means[1])
    return np.mean(per_task, axis=0)


def paired_difference(a: list[dict], b: list[dict], draws: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Mean over tasks of success(a) − success(b) over the training seeds both arms have, its 95 %
    paired-bootstrap interval (the same resampled seeds and test episodes for both arms) and the
    difference per shared seed. A seed only one arm has so far is left out: mid-sweep, comparing
    different seed sets would mix training-seed noise into the difference."""
    ta, tb = outcome_table(a), outcome_table(b)
    shared = sorted(set(ta) & set(tb))
    if not shared:
        raise ValueError("the two arms share no training seed")
    ta, tb = {s: ta[s] for s in shared}, {s: tb[s] for s in shared}
    tasks = sorted(set.intersection(*(set(t) for t in list(ta.values()) + list(tb.values()))))
    n_eps = {t: min(len(x[t]) for x in list(ta.values()) + list(tb.values())) for t in tasks}

    def diff(sa: list[int], sb: list[int], idx: dict[str, np.ndarray]) -> float:
        return float(
            np.mean(
                [
                    np.mean([ta[s][t][idx[t]].mean() for s in sa])
                    - np.mean([tb[s][t][idx[t]].mean() for s in sb])
                    for t in tasks
                ]
            )
        )

    full = {t: np.arange(n_eps[t]) for t in tasks}
    boots = _bootstrap(ta, tb, shared, tasks, n_eps, draws, np.random.default_rng(seed))
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return {
        "difference": diff(shared, shared, full),
        "ci95": [float(lo), float(hi)],
        "per_seed": {s: diff([s], [s], full) for s in shared},
        "tasks": tasks,
    }


def main() -> None:
    """``python -m experiments.ablation_stats EVAL_JSON CHECKPOINT_DIR OUT_JSON``:
    write the slim, committable form of one evaluation."""
    import json
    import sys
    from pathlib import Path

    evaluation, checkpoint, out = (Path(a) for a in sys.argv[1:4])
    meta_path = checkpoint / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else None
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(slim(json.loads(evaluation.read_text()), meta), indent=0) + "\n")


if __name__ == "__main__":
    main()
