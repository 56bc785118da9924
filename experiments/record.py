"""Reading the committed result files: JSON records, their dates, and the small formatting every
generated page shares."""

from __future__ import annotations

import datetime
import json
import subprocess
from functools import cache
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"


def load(path: Path) -> Any:
    return json.loads(path.read_text())


@cache
def _dates() -> dict[str, str]:
    """Repository path -> the date of the commit that last wrote that file's content (renames carried
    over, so moving a result file keeps its date)."""
    out = subprocess.run(
        ["git", "log", "--reverse", "-M", "--name-status", "--format=@%as", "--", "."],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    ).stdout
    dates: dict[str, str] = {}
    day = ""
    for line in out.splitlines():
        if line.startswith("@"):
            day = line[1:]
            continue
        parts = line.split("\t")
        if len(parts) == 3 and parts[0].startswith("R"):
            old, new = parts[1], parts[2]
            dates[new] = dates.pop(old, day) if parts[0] == "R100" else day
        elif len(parts) == 2 and parts[0] in ("A", "M"):
            dates[parts[1]] = day
        elif len(parts) == 2 and parts[0] == "D":
            dates.pop(parts[1], None)
    return _uncommitted(dates)


def _uncommitted(dates: dict[str, str]) -> dict[str, str]:
    """A result written but not committed yet is dated today, the day it will be committed with the
    page that shows it; a moved one keeps its date."""
    out = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    ).stdout
    today = datetime.date.today().isoformat()
    for line in out.splitlines():
        code, name = line[:2], line[3:]
        if "R" in code:
            old, new = name.split(" -> ")
            dates[new] = dates.pop(old, today)
        elif code.strip() and name.startswith("results/"):
            dates[name] = today
    return dates


def dated(path: Path) -> str:
    """``results/x.json`` (date): how a page names the file a figure comes from."""
    rel = path.relative_to(ROOT).as_posix()
    return f"`{rel}` ({_dates().get(rel, 'not committed')})"


def dated_folder(folder: Path, pattern: str = "*.json") -> str:
    """A folder of records, with the date of its newest record."""
    rel = folder.relative_to(ROOT).as_posix()
    days = [_dates().get(p.relative_to(ROOT).as_posix(), "") for p in folder.rglob(pattern)]
    return f"`{rel}/` (newest {max(days) if any(days) else 'not committed'})"


def pct(rate: float) -> str:
    return f"{100 * rate:.0f} %"


def interval(lo: float, hi: float) -> str:
    return f"[{100 * lo:.0f}–{100 * hi:.0f}]"


def points(d: dict[str, Any]) -> str:
    """A paired difference: points, its 95 % bootstrap interval and the per-seed figures."""
    lo, hi = d["ci95"]
    seeds = "/".join(f"{100 * v:+.0f}" for v in d["per_seed"].values())
    return f"{100 * d['difference']:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}] (seeds {seeds})"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)
