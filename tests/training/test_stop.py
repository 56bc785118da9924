"""Ctrl-C (or SIGTERM) during `tacforcing train` keeps the run: the state is saved at the step
reached, long before the first --val-every, and the same command resumes from it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from tacforcing.server.training.random_demos import write_random_demos

CLI = [sys.executable, "-m", "tacforcing.client.cli", "train"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stopped_run_saves_its_state_and_resumes(tmp_path, signum):
    write_random_demos(tmp_path / "demos", episodes=3, length=30)
    out = tmp_path / "run"
    argv = [*CLI, "--data", str(tmp_path / "demos"), "--out", str(out), "--batch-size", "2"]
    argv += ["--steps", "100000", "--val-every", "100000"]  # no save of its own before the stop
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 300
        while not (out / "config.json").exists() and time.monotonic() < end:  # the loop has begun
            time.sleep(0.2)
        time.sleep(2.0)  # some steps
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == (130 if signum == signal.SIGINT else 128 + signum), stderr[-2000:]
    assert "Traceback" not in stderr, stderr[-2000:]
    step = torch.load(out / "train_state.pt", weights_only=True)["step"]
    assert 0 < step < 100000 and f"stopped at step {step}: state saved" in stdout
    assert (out / "checkpoint" / "model.safetensors").exists()
    again = subprocess.run([*argv[:-4], "--steps", str(step + 1)], env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"resumed from {out / 'train_state.pt'} at step {step}" in again.stdout
