"""Failures are placed on a later chunk's first block only when the failing action is there."""

from __future__ import annotations

import json

from experiments.failure_timing import at_chunk_start, failure_timing, main


def test_only_the_first_block_of_a_later_chunk_counts():
    h, b = 50, 5
    # steps = actions taken; the failing action is steps - 1
    assert [at_chunk_start(s, h, b) for s in (50, 51, 55, 56, 101, 105, 106)] == [
        False,
        True,
        True,
        False,
        True,
        True,
        False,
    ]
    assert not at_chunk_start(1, h, b)  # the first chunk starts from rest: not a boundary


def test_counts_by_task_and_cause(tmp_path, capsys):
    episodes = [
        {"task": "lift_can", "seed": 0, "success": False, "failure": "crushed", "steps": 51},
        {"task": "lift_can", "seed": 1, "success": False, "failure": "crushed", "steps": 30},
        {"task": "lift_can", "seed": 2, "success": True, "failure": None, "steps": 51},
        {"task": "lift_bar", "seed": 0, "success": False, "failure": "slipped", "steps": 120},
    ]
    got = failure_timing(episodes, 50, 5)
    assert got["lift_can"] == {
        "episodes": 3,
        "failures": 2,
        "chunk_start": {"crushed": 1},
        "elsewhere": {"crushed": 1},
    }
    assert got["lift_bar"]["chunk_start"] == {} and got["lift_bar"]["elsewhere"] == {"slipped": 1}
    path = tmp_path / "eval.json"
    path.write_text(json.dumps({"episodes": episodes}))
    main([str(path), "--json", str(tmp_path / "out.json")])
    assert "| eval.json | lift_can | 3 | 2 | 1 (crushed 1) | 1 |" in capsys.readouterr().out
    assert json.loads((tmp_path / "out.json").read_text())["eval.json"]["lift_can"]["failures"] == 2


def test_pooling_sums_the_seeds_of_a_configuration(tmp_path, capsys):
    crushed = {"task": "lift_can", "seed": 0, "success": False, "failure": "crushed", "steps": 51}
    for seed in (0, 1):
        (tmp_path / f"eval-base_la-s{seed}.json").write_text(
            json.dumps({"episodes": [crushed, {**crushed, "steps": 9}]})
        )
    main([str(p) for p in sorted(tmp_path.glob("eval-*.json"))] + ["--pool"])
    assert "| base_la | lift_can | 4 | 4 | 2 (crushed 2) | 2 |" in capsys.readouterr().out
