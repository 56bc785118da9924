"""The README's main job: `tacforcing demo` with the shipped checkpoint, over a real gRPC server."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tacforcing.server.evaluation.demo import shipped_checkpoint

pytest.importorskip("mujoco")


def test_shipped_checkpoint_is_small_and_records_how_it_was_made():
    folder = shipped_checkpoint()
    size = sum(f.stat().st_size for f in folder.iterdir())
    assert size < 20 * 2**20
    meta = json.loads((folder / "meta.json").read_text())
    assert any("tacforcing train" in line for line in meta["produced_by"])


def test_demo_runs_episodes_and_writes_a_recording(tmp_path):
    cli = Path(sys.executable).parent / "tacforcing"
    out = subprocess.run(
        [str(cli), "demo", "--task", "lift_can", "--episodes", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| | lift_can |" in out.stdout and "control steps" in out.stdout
    assert "(95 % interval) over 1 episodes" in out.stdout
    assert "WARNING" not in out.stderr and "warning" not in out.stderr.lower(), out.stderr[-2000:]
    recording = tmp_path / "tacforcing_demo.rrd"
    assert recording.exists() and recording.stat().st_size > 10_000


def test_the_demo_quotes_only_evaluations_made_on_this_simulator(tmp_path):
    from tacforcing.server.evaluation.demo import headline
    from tacforcing.sim.spec import SIMULATOR_VERSION

    summary = {"all": {"success_rate": 0.25, "ci95": [0.1, 0.5], "episodes": 20}}
    old = {"model_id": "m", "summary": {"all": {"success_rate": 0.65, "ci95": [0.6, 0.7], "episodes": 400}}}
    (tmp_path / "eval.json").write_text(json.dumps([old]))
    line = headline(summary, tmp_path, "m")
    assert "65 %" not in line and "earlier version of the simulator" in line
    new = {
        **old,
        "simulator": SIMULATOR_VERSION,
        "summary": {"all": {"success_rate": 0.3, "ci95": [0.2, 0.4], "episodes": 100}},
    }
    (tmp_path / "eval.json").write_text(json.dumps([old, new]))
    assert "of 100 episodes (eval.json)" in headline(summary, tmp_path, "m")
