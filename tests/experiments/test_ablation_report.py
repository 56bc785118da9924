"""The ablation table pools seeds, orders the configurations and marks the validation-chosen window."""

import json

from experiments.ablation_report import ablation_table, best_window


def write_eval(folder, name, seed, wins, n=10):
    folder.mkdir(parents=True, exist_ok=True)
    summary = {t: {"successes": wins, "episodes": n, "success_rate": wins / n} for t in ("lift_can", "all")}
    (folder / f"eval-{name}-s{seed}.json").write_text(json.dumps({"summary": summary}))


def test_table_pools_seeds_and_picks_window(tmp_path):
    write_eval(tmp_path, "tacforcing", 0, 6)
    write_eval(tmp_path, "tacforcing", 1, 8)
    write_eval(tmp_path, "base", 0, 2)
    write_eval(tmp_path / "val", "tacforcing", 0, 3)
    for w, wins in ((1, 9), (2, 5)):
        write_eval(tmp_path, f"tacforcing_w{w}", 0, 7)
        write_eval(tmp_path / "val", f"tacforcing_w{w}", 0, wins)
    assert best_window(tmp_path) == "tacforcing_w1"
    rows = ablation_table(tmp_path).splitlines()
    assert rows[2].startswith("| base | 1 | 20 [")
    assert rows[3].startswith("| tacforcing | 2 | 70 [") and "(60/80)" in rows[3]
    assert any(r.startswith("| tacforcing_w1 (chosen on validation) |") for r in rows)


def test_the_paper_schedule_can_win_validation(tmp_path):
    write_eval(tmp_path / "val", "tacforcing", 0, 9)
    write_eval(tmp_path / "val", "tacforcing_w5", 0, 4)
    write_eval(tmp_path, "tacforcing", 0, 9)
    write_eval(tmp_path, "tacforcing_w5", 0, 4)
    assert best_window(tmp_path) == "tacforcing"
    assert not any("chosen on validation" in r for r in ablation_table(tmp_path).splitlines())
