"""The ablation table pools seeds, orders the configurations and marks the validation-chosen window."""

import json

import pytest

from tacforcing.server.evaluation.ablation_report import ablation_table, best_window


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


def test_the_table_is_spliced_between_its_markers_and_a_readme_without_them_is_left_alone(tmp_path):
    from tacforcing.server.evaluation.ablation_report import README_END, README_START, splice_into_readme

    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{README_START}| old |{README_END}(plot.png)\nafter\n")
    splice_into_readme(readme, "| new |")
    assert readme.read_text() == f"intro\n{README_START}| new |{README_END}(plot.png)\nafter\n"
    plain = tmp_path / "OTHER.md"
    plain.write_text("no markers\n")
    with pytest.raises(SystemExit, match="markers"):
        splice_into_readme(plain, "| new |")
    assert plain.read_text() == "no markers\n"
