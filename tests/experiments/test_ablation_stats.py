"""The ablation's committed records and paired differences: a real gap gets an interval above zero, two
identical arms an interval around zero, and the records carry the fields the README's table reads."""

import json

import numpy as np

from experiments.ablation_report import load_runs
from experiments.ablation_stats import paired_difference, records, slim

TASKS = ("lift_can", "insert_peg")


def fake_eval(rate: float, seed: int, n: int = 100) -> dict:
    rng = np.random.default_rng(seed)
    episodes = [
        {
            "task": t,
            "seed": 300000 + i,
            "success": bool(rng.random() < rate),
            "failure": None,
            "steps": 50,
            "rtt_ms": [1.0] * 10,
        }
        for t in TASKS
        for i in range(n)
    ]
    summary = {
        t: {
            "episodes": n,
            "successes": sum(e["success"] for e in episodes if e["task"] == t),
            "rtt_ms": [1.0],
        }
        for t in TASKS
    }
    return {
        "checkpoint": "c",
        "model_id": "m",
        "mode": "tacforcing",
        "window": None,
        "plan": {"seed0": 300000, "episodes": n},
        "summary": summary,
        "episodes": episodes,
    }


def write(folder, name, seed, rate):
    folder.mkdir(parents=True, exist_ok=True)
    record = slim(fake_eval(rate, seed * 7 + len(name)), {"step": 4000, "train_options": {}})
    (folder / f"eval-{name}-s{seed}.json").write_text(json.dumps(record))
    return record


def test_slim_keeps_outcomes_and_drops_timings():
    record = slim(fake_eval(0.5, 0), {"step": 4000})
    assert record["train_steps"] == 4000 and len(record["episodes"]) == 200
    assert "rtt_ms" not in record["episodes"][0] and "rtt_ms" not in record["summary"]["lift_can"]


def test_records_one_per_config_seed_task(tmp_path):
    for seed in (0, 1, 2):
        write(tmp_path, "base", seed, 0.3)
    recs = records(load_runs(tmp_path))
    assert len(recs) == 3 * len(TASKS)
    assert set(recs[0]) == {"config", "seed", "task", "episodes", "successes", "test_seed0", "steps"}
    assert {r["seed"] for r in recs} == {0, 1, 2} and all(r["steps"] == 4000 for r in recs)


def test_paired_bootstrap_separates_a_real_gap_and_not_noise(tmp_path):
    for seed in (0, 1, 2):
        write(tmp_path, "good", seed, 0.8)
        write(tmp_path, "bad", seed, 0.3)
        write(tmp_path, "same", seed, 0.3)
    runs = load_runs(tmp_path)
    gap = paired_difference(runs["good"], runs["bad"], draws=300)
    assert 0.4 < gap["difference"] < 0.6 and gap["ci95"][0] > 0.3
    assert all(v > 0 for v in gap["per_seed"].values())
    null = paired_difference(runs["same"], runs["bad"], draws=300)
    assert null["ci95"][0] < 0 < null["ci95"][1]


def test_difference_uses_only_the_training_seeds_both_arms_have(tmp_path) -> None:
    write(tmp_path, "good", 0, 0.8)
    write(tmp_path, "good", 1, 0.8)
    write(tmp_path, "bad", 0, 0.3)
    write(tmp_path, "bad", 1, 0.3)
    write(tmp_path, "bad", 2, 0.0)  # a seed "good" does not have yet: must not drag "bad" down
    runs = load_runs(tmp_path)
    gap = paired_difference(runs["good"], runs["bad"], draws=200)
    shared_only = [r for r in runs["bad"] if r.get("train_seed", 0) != 2]
    assert len(shared_only) == 2
    assert sorted(gap["per_seed"]) == [0, 1]
    assert gap == paired_difference(runs["good"], shared_only, draws=200)
