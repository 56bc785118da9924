"""Success against a hidden parameter: seeds map back to the scene's parameter, bins count right."""

from __future__ import annotations

import json

from experiments.success_by_hidden import analyse, bin_episodes, failure_phases, hidden_values
from tacforcing.sim.tasks.insert_peg import OFFSET_RANGE


def test_hidden_values_come_back_from_the_seed_alone() -> None:
    first = hidden_values("insert_peg", [300000, 300001, 300002], "hole_offset_y")
    again = hidden_values("insert_peg", [300002, 300000], "hole_offset_y")
    assert again[300000] == first[300000] and again[300002] == first[300002]
    assert all(abs(v) <= OFFSET_RANGE for v in first.values())
    assert len(set(first.values())) == 3


def test_bins_hold_equal_counts_in_parameter_order() -> None:
    values = dict(enumerate([0.5, -0.4, 0.3, -0.2, 0.1, 0.0, 0.7, -0.6]))
    episodes = [
        {"seed": s, "success": values[s] > 0, "failure": None if values[s] > 0 else "crushed"} for s in values
    ]
    signed = bin_episodes(episodes, values, bins=2, absolute=False)
    assert [r["episodes"] for r in signed] == [4, 4]
    assert signed[0]["high"] <= signed[1]["low"]
    assert signed[0]["successes"] == 0 and signed[0]["failures"] == {"crushed": 4}
    assert signed[1]["successes"] == 4 and signed[1]["failures"] == {}  # 0.0 fell in the low bin
    by_size = bin_episodes(episodes, values, bins=2, absolute=True)
    assert by_size[0]["high"] <= 0.3 < by_size[1]["low"] + 1e-9


def test_analyse_reads_eval_summaries(tmp_path) -> None:
    summary = {
        "episodes": [
            {
                "task": "insert_peg",
                "seed": 300000 + i,
                "success": i % 2 == 0,
                "failure": None if i % 2 == 0 else "not_inserted",
            }
            for i in range(4)
        ]
    }
    path = tmp_path / "eval-x.json"
    path.write_text(json.dumps(summary))
    result = analyse([path], "insert_peg", "hole_offset_y", bins=2, absolute=True)
    rows = result["eval-x.json"]
    assert sum(r["episodes"] for r in rows) == 4 and sum(r["successes"] for r in rows) == 2


def test_failures_split_at_the_hidden_step() -> None:
    steps_at = {0: 60.0, 1: 60.0, 2: 100.0, 3: 80.0}
    episodes = [
        {"seed": 0, "success": False, "failure": "crushed", "steps": 60},  # action 59: before the step
        {"seed": 1, "success": False, "failure": "slipped", "steps": 61},  # action 60: at the step
        {"seed": 2, "success": False, "failure": "dropped", "steps": 131},
        {"seed": 3, "success": True, "failure": None, "steps": 125},
    ]
    phases = failure_phases(episodes, steps_at)
    assert phases["before"] == {"crushed": 1}
    assert phases["after"] == {"slipped": 1, "dropped": 1}
    assert phases["after_steps_median"] == 15.0  # offsets 0 and 30
    assert failure_phases(episodes[3:], steps_at) == {"before": {}, "after": {}, "after_steps_median": None}
