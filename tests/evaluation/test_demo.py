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
