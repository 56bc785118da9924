"""Long commands report progress per item with an ETA (collect per episode, train, eval)."""

from __future__ import annotations

import io
import re
import sys

from tacforcing.client.progress import Progress, duration

ETA = re.compile(r"\| \d+ (s|min \d\d s) elapsed, ETA \d+ (s|min \d\d s|h \d\d min)$")


def test_every_item_gets_a_line_with_an_eta():
    out = io.StringIO()
    bar = Progress(3, unit="episodes", every=1, stream=out)
    for i in range(3):
        bar.update(1, f"lift_can seed {i}: success")
    lines = out.getvalue().splitlines()
    assert [line.split(" |")[0] for line in lines] == [
        "1/3 episodes (33%) lift_can seed 0: success",
        "2/3 episodes (66%) lift_can seed 1: success",
        "3/3 episodes (100%) lift_can seed 2: success",
    ]
    assert all(ETA.search(line) for line in lines), lines


def test_percent_steps_by_default_after_a_first_line():
    out = io.StringIO()
    bar = Progress(100, unit="step", stream=out)
    for _ in range(100):
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert len(lines) == 21 and lines[0].startswith("1/100 step (1%)")  # the first, then every 5 %
    assert lines[-1].startswith("100/100 step (100%)")


def test_duration_reads_well():
    assert [duration(s) for s in (4.4, 65, 3725)] == ["4 s", "1 min 05 s", "1 h 02 min"]


def test_collect_prints_a_line_per_episode(tmp_path, capsys, monkeypatch):
    from tacforcing.sim.collect import collect

    monkeypatch.setitem(sys.modules, "tqdm", None)  # the plain lines (the vlm extra brings tqdm's bar)
    collect(["insert_peg"], 2, str(tmp_path), image_size=16)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("1/2 episodes (50%) insert_peg seed 0: ")
    assert all(ETA.search(line) for line in lines), lines
