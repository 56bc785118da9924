"""`python -m tacforcing.sim.expert_eval` writes the per-task record the README's expert table reads."""

import json
import subprocess
import sys


def test_expert_eval_writes_reactive_and_touch_free_records(tmp_path):
    out = tmp_path / "experts.json"
    cmd = [
        sys.executable,
        "-m",
        "tacforcing.sim.expert_eval",
        "--task",
        "lift_can",
        "--episodes",
        "3",
        "--seed0",
        "123",
        "--tune-episodes",
        "2",
        "--json",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    (record,) = json.loads(out.read_text())
    assert record["task"] == "lift_can" and record["episodes"] == 3 and record["test_seed0"] == 123
    assert 0.0 <= record["best_touch_free"] <= 1.0 and record["reactive"] == 1.0
    assert sum(record["touch_free_failures"].values()) == round(3 * (1 - record["best_touch_free"]))
    assert "grip" in record["touch_free_plan"] and record["touch_free_tuning"]["episodes"] == 2
