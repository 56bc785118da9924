"""What `pip install .` ships: the library and the shipped demo checkpoint, no experiment code and no
result file (those live in experiments/ and results/ of the checkout)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT_MODULES = re.compile(
    r"(^|/)(experiments|results)/|/(ablation_\w+|failure_timing|grip_trace|success_by_hidden|learning_curves|"
    r"offline_metrics|results_page|bench_page)\.py$"
)
RESULT_FILES = re.compile(r"(^|/)(eval-[^/]*\.json|bench_[^/]*\.json|table\.md|[^/]*\.jsonl)$")


def checkout_copy(target: Path) -> Path:
    """The working tree's files (tracked and new, not ignored) in ``target``: a build there cannot
    pick up a stale ``build/`` folder of the checkout."""
    names = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\0")
    for name in filter(None, names):
        source = ROOT / name
        if source.is_file() and not source.is_symlink():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)
    return target


def built_wheel(out: Path) -> list[str]:
    source = checkout_copy(out / "src")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(source),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = out.glob("tacforcing-*.whl")
    return zipfile.ZipFile(wheel).namelist()


def test_the_wheel_ships_no_experiment_module_and_no_result_file(tmp_path):
    names = built_wheel(tmp_path)
    assert "tacforcing/client/cli.py" in names and "tacforcing/server/serving/core.py" in names
    assert [n for n in names if EXPERIMENT_MODULES.search(n)] == []
    assert [n for n in names if RESULT_FILES.search(n)] == []
