"""The ablation as a picture: success per task and configuration with 95 % intervals (OpenCV only).

python -m experiments.ablation_plot runs/ablation results/ablation.png [GLOB]

Without GLOB every configuration but the continuity study's (``<arm>_c<C>``); with it, only the
configurations whose name matches (``'*_c[0-9]*'``: the continuity study's own figure).
"""

from __future__ import annotations

import fnmatch
import sys
from pathlib import Path

import numpy as np

from experiments.ablation_report import ORDER, load_runs
from tacforcing.server.evaluation.report import wilson_interval

ARM_COLOURS = {  # BGR, one hue per arm; a later sweep's arm is a darker shade of it
    "base": (180, 180, 180),
    "fixed_tactile": (120, 170, 230),
    "no_eata": (90, 200, 250),
    "tacforcing": (60, 120, 240),
    "tacforcing_strict": (80, 190, 120),
    "tacforcing_w5": (40, 110, 60),
}
SWEEP_SHADES = {"_la": 0.65, "_rel": 0.4, "_c0": 1.0, "_c5": 0.55}
CONTINUITY_GLOB = "*_c[0-9]*"


def colour(name: str) -> tuple[int, int, int]:
    """The arm's hue, darker for the later sweeps (``_la``, ``_rel``); grey-blue for anything else."""
    arm = name.split(" ")[0]
    shade = 1.0
    for suffix, factor in SWEEP_SHADES.items():
        if arm.endswith(suffix):
            arm, shade = arm.removesuffix(suffix), factor
    b, g, r = ARM_COLOURS.get(arm, (150, 120, 90))
    return int(b * shade), int(g * shade), int(r * shade)


def pooled(runs: list[dict], task: str) -> tuple[float, float, float]:
    wins = sum(r["summary"][task]["successes"] for r in runs)
    n = sum(r["summary"][task]["episodes"] for r in runs)
    lo, hi = wilson_interval(wins, n)
    return wins / n, lo, hi


def selected(names: list[str], glob: str | None) -> list[str]:
    """The configurations a figure shows: those matching ``glob``, or (None) all but continuity's."""
    if glob is None:
        return [n for n in names if not fnmatch.fnmatchcase(n, CONTINUITY_GLOB)]
    return [n for n in names if fnmatch.fnmatchcase(n, glob)]


def _text(img: np.ndarray, text: str, at: tuple[int, int], scale: float, colour: tuple = (0, 0, 0)) -> None:
    import cv2

    cv2.putText(img, text, at, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def _bars(
    img: np.ndarray, runs: dict, names: list[str], tasks: list[str], frame: tuple[int, int, int, int]
) -> None:
    """One group of bars per task, a bar per configuration with its interval; the y grid."""
    import cv2

    left, top, plot_h, w = frame
    for pct in range(0, 101, 25):
        y = top + int(plot_h * (1 - pct / 100))
        cv2.line(img, (left, y), (w - 10, y), (225, 225, 225), 1)
        _text(img, f"{pct}", (15, y + 5), 0.45, (90, 90, 90))
    group, bar = 220, max(8, 180 // len(names))
    for t, task in enumerate(tasks):
        x0 = left + 10 + t * group
        _text(img, task, (x0, top + plot_h + 25), 0.55)
        for i, name in enumerate(names):
            rate, lo, hi = pooled(runs[name], task)
            x = x0 + i * bar
            cv2.rectangle(
                img, (x, top + int(plot_h * (1 - rate))), (x + bar - 3, top + plot_h), colour(name), -1
            )
            cx = x + (bar - 3) // 2
            cv2.line(
                img, (cx, top + int(plot_h * (1 - hi))), (cx, top + int(plot_h * (1 - lo))), (0, 0, 0), 1
            )


def _legend(img: np.ndarray, runs: dict, names: list[str], left: int, y0: int) -> None:
    import cv2

    for i, name in enumerate(names):
        x, y = left + 10 + (i % 4) * 230, y0 + 55 + (i // 4) * 22
        cv2.rectangle(img, (x, y - 12), (x + 16, y + 2), colour(name), -1)
        seeds = len(runs[name])
        _text(img, f"{name} ({seeds} seed{'s' if seeds > 1 else ''})", (x + 22, y), 0.5)


def draw(root: Path, out: Path, glob: str | None = None) -> None:
    import cv2

    runs = load_runs(root)
    runs = {n: runs[n] for n in selected(list(runs), glob)}
    if not runs:
        raise SystemExit(f"no configuration under {root} matches {glob!r}")
    names = sorted(runs, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    tasks = list(next(iter(runs.values()))[0]["summary"])  # includes "all"
    rows = (len(names) + 3) // 4  # legend rows, four names a row
    w, left, top, bottom = 220 * len(tasks) + 80, 60, 40, 66 + 22 * rows
    h = 350 + bottom
    img = np.full((h, w, 3), 255, np.uint8)
    _bars(img, runs, names, tasks, (left, top, h - top - bottom, w))
    _legend(img, runs, names, left, h - bottom)
    _text(img, "closed-loop success % (95% Wilson interval, episodes pooled over seeds)", (left, 25), 0.55)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), img)


if __name__ == "__main__":
    draw(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else None)
