"""`collect --workers 2` records what one process records: the same episodes, files and manifest."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tacforcing.sim.collect import collect
from tacforcing.sim.workers import ordered_map


def _square(x: int) -> int:
    return x * x


def _no_setup() -> None:
    pass


def _contents(root: Path) -> tuple[list[dict], dict[str, dict[str, np.ndarray]]]:
    """The manifest's entries without their digests (a zip member records its write time) and
    every episode's arrays."""
    entries = json.loads((root / "manifest.json").read_text())["episodes"]
    arrays = {}
    for e in entries:
        with np.load(root / e.pop("file")) as f:
            arrays[f"{e['task']}/{e['seed']}"] = {k: f[k] for k in f.files}
        e.pop("sha256")
    return entries, arrays


def test_results_come_back_in_job_order():
    assert list(ordered_map(_square, list(range(7)), 3, _no_setup)) == [x * x for x in range(7)]


def test_two_workers_record_what_one_records(tmp_path):
    tasks = ["lift_can", "wipe_board"]
    collect(tasks, 2, str(tmp_path / "one"), seed=3, image_size=16, progress=False)
    collect(tasks, 2, str(tmp_path / "two"), seed=3, image_size=16, progress=False, workers=2)
    one, two = _contents(tmp_path / "one"), _contents(tmp_path / "two")
    assert one[0] == two[0] and [(e["task"], e["seed"]) for e in one[0]] == [
        (t, s) for t in tasks for s in (3, 4)
    ]
    for episode, arrays in one[1].items():
        assert arrays.keys() == two[1][episode].keys()
        for name, values in arrays.items():
            np.testing.assert_array_equal(values, two[1][episode][name], err_msg=f"{episode} {name}")


def test_workers_must_be_positive(tmp_path):
    with pytest.raises(ValueError, match="workers"):
        collect(["lift_can"], 1, str(tmp_path), workers=0)
