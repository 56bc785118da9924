"""Read a recorded .rrd back with the Rerun CLI of this venv: its entity paths and timelines."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

RERUN = Path(sys.executable).with_name("rerun")


def verify(path: Path) -> None:
    out = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def contents(path: Path) -> tuple[set[str], set[str]]:
    """(entity paths, timeline names) from ``rerun rrd stats``."""
    out = subprocess.run([str(RERUN), "rrd", "stats", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr

    def section(title: str) -> set[str]:
        body = out.stdout.split(title, 1)[1].split("\n\n", 1)[0]
        return {m.group(1) for m in re.finditer(r"^(\S+): \d+$", body, re.M)}

    return section("Num chunks per entity"), section("Num chunks per index")


def printed(path: Path) -> str:
    """Every chunk of the file, data included (``rerun rrd print -vvv``): blueprint and recording."""
    out = subprocess.run(
        [str(RERUN), "rrd", "print", "-vvv", str(path)], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


VIEW_ROW = re.compile(r"┆ \[(2D|3D|TimeSeries|TextLog|TextDocument)\] *┆ \[([^\]]*)\] *┆ \[([^\]]*)\]")


def blueprint_views(text: str) -> set[tuple[str, str, str]]:
    """(kind, name, origin) of every view the file's blueprint(s) declare."""
    return {m.groups() for m in VIEW_ROW.finditer(text)}
