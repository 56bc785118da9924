"""Shared by the deploy tests: the deploy folder and the commands its files run."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

DEPLOY = Path(__file__).parents[2] / "deploy"


def runs_help(argv: list[str]) -> str:
    """``argv --help``'s output, failing the test unless it exits 0 (``tacforcing…`` from this venv)."""
    exe = shutil.which(argv[0], path=str(Path(sys.executable).parent)) or shutil.which(argv[0])
    assert exe, f"{argv[0]} is not installed"
    out = subprocess.run([exe, *argv[1:], "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout
