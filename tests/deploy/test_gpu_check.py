"""deploy/gpu_check.sh runs here as its own dry run (--device cpu, small sizes), so the script the
first GPU machine runs has run before: every step succeeds and leaves its JSON."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]

pytest.importorskip("torch")
pytest.importorskip("mujoco")


@pytest.mark.hang_s(300)
def test_the_dry_run_runs_every_step(tmp_path):
    env = {**os.environ, "TACFORCING": str(Path(sys.executable).with_name("tacforcing"))}
    out = tmp_path / "check"
    done = subprocess.run(
        ["bash", str(ROOT / "deploy" / "gpu_check.sh"), "--device", "cpu", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=280,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ok"] and [s["step"] for s in summary["steps"]] == [
        "bench_model",
        "bench_serve",
        "train",
        "episode",
    ]
    assert json.loads((out / "bench_model.json").read_text())["device"] == "cpu"
    assert "vlm_chunk_start_ms" in json.loads((out / "bench_model.json").read_text())
    assert json.loads((out / "bench_serve.json").read_text())["device"] == "cpu"
    assert json.loads((out / "train.json").read_text())["step"] > 0
    assert json.loads((out / "episode.json").read_text())["episodes"] == 1
