"""docs/testbed.md shows what the sweep's files say, and a dash where a condition was not measured."""

import json

from experiments import testbed_page
from tacforcing.sim.spec import SIMULATOR_VERSION


def write(folder, name, **fields):
    (folder / f"{name}.json").write_text(json.dumps([{**fields, "simulator": SIMULATOR_VERSION}]))


def test_the_page_reads_each_condition_from_its_file(tmp_path):
    first = {
        "episodes_without": 1,
        "min": 55.0,
        "p10": 60.0,
        "median": 95.0,
        "p90": 130.0,
        "max": 140.0,
        "by_chunk": [0, 90, 109],
    }
    write(tmp_path, "lift_can_refresh_block", reactive=0.995, episodes=200, first_reaction_step=first)
    write(
        tmp_path,
        "lift_can_refresh_chunk",
        reactive=0.08,
        episodes=200,
        first_reaction_step={"episodes_without": 200},
    )
    write(tmp_path, "lift_can_touch_free", reactive=1.0, best_touch_free=0.185)
    write(tmp_path, "lift_can_noise_grip2_arm1", reactive=0.97)
    write(tmp_path, "lift_can_leak_probe", r2_best={"added_mass": {"touch_free": 0.03, "touch": 0.97}})
    summary = {
        "episodes": 25,
        "successes": 2,
        "success_rate": 0.08,
        "ci95": [0.02, 0.25],
        "failures": {"dropped": 23},
    }
    checkpoint = {"plan": {"episodes": 25, "seed0": 2100000}, "summary": {"lift_can": summary}}
    (tmp_path / "demo_checkpoint_eval_seed2100000.json").write_text(
        json.dumps({**checkpoint, "simulator": SIMULATOR_VERSION})
    )
    page = testbed_page.page(tmp_path)
    assert "| lift_can | 8 % [2 %–25 %] | 2/25 | dropped 23 |" in page
    assert (
        "`tacforcing eval --checkpoint server/assets/demo_checkpoint --task all --episodes 25 --seed0 2100000`:"
        in page
    )
    row = next(line for line in page.splitlines() if line.startswith("| lift_can | — | 99.5 %"))
    assert "| 8 % | — | +92 | 18.5 % |" in row  # chunk, never (not run), the gap, the touch-free plan
    assert "| lift_can | 99.5 % | — | — | — | — | 97 % |" in page
    assert "| lift_can | 55 / 60 / 95 / 130 / 140 | 0 · 90 · 109 | 1 | 200 |" in page
    assert "| lift_can | added_mass | 0.03 | — | 0.97 |" in page  # the expert replay not probed
    assert "| insert_peg | — | — | — | — |" in page  # nothing measured: nothing claimed


def test_records_of_an_older_simulator_are_retired(tmp_path):
    old = {"reactive": 1.0, "episodes": 200, "simulator": SIMULATOR_VERSION - 1}
    (tmp_path / "lift_can_refresh_block.json").write_text(json.dumps([old]))
    checkpoint = {"plan": {"episodes": 25, "seed0": 1}, "summary": {}, "simulator": SIMULATOR_VERSION - 1}
    (tmp_path / "demo_checkpoint_eval_seed1.json").write_text(json.dumps(checkpoint))
    page = testbed_page.page(tmp_path)
    assert "| lift_can | — | — |" in page and "--seed0 1`" not in page
