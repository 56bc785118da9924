"""Validation-loss curves of training runs as a picture (OpenCV only): the ablation's budget check.

    python -m experiments.learning_curves OUT.png RUN_DIR [RUN_DIR ...]

Each run's ``log.jsonl`` gives the held-out validation loss every ``--val-every`` steps: the mean
(thick) and block 1's, the block executed first in every chunk (thin).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

COLOURS = [(60, 60, 60), (40, 110, 230), (80, 170, 60), (200, 120, 40), (150, 60, 170)]  # BGR


def read_curve(run: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean validation loss, block-1 validation loss) of one run."""
    rows = [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines() if line.strip()]
    rows = [r for r in rows if "val_loss" in r]
    return (
        np.array([r["step"] for r in rows]),
        np.array([r["val_loss"] for r in rows]),
        np.array([r["val_per_block"][0] for r in rows]),
    )


def draw(runs: list[Path], out: Path) -> None:
    import cv2

    curves = {run.name: read_curve(run) for run in runs}
    w, h, left, top, bottom = 760, 420, 60, 40, 70
    img = np.full((h, w, 3), 255, np.uint8)
    top_loss = max(float(np.percentile(c[1], 90)) for c in curves.values()) * 1.3
    last = max(int(c[0].max()) for c in curves.values())

    def xy(step: float, loss: float) -> tuple[int, int]:
        x = left + int((w - left - 20) * step / last)
        return x, top + int((h - top - bottom) * (1 - min(loss, top_loss) / top_loss))

    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        y = xy(0, frac * top_loss)[1]
        cv2.line(img, (left, y), (w - 20, y), (225, 225, 225), 1)
        cv2.putText(img, f"{frac * top_loss:.2f}", (8, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (90, 90, 90), 1)
    for i, (name, (steps, mean, first)) in enumerate(curves.items()):
        colour = COLOURS[i % len(COLOURS)]
        cv2.polylines(img, [np.array([xy(s, v) for s, v in zip(steps, mean, strict=True)])], False, colour, 2)
        cv2.polylines(
            img, [np.array([xy(s, v) for s, v in zip(steps, first, strict=True)])], False, colour, 1
        )
        cv2.putText(img, name, (left + 10 + 200 * i, h - 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1)
    cv2.putText(
        img, f"step (0 - {last})", (w // 2 - 40, h - 45), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1
    )
    cv2.putText(
        img,
        "held-out validation loss: mean over blocks (thick), block 1 (thin)",
        (left, 25),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (0, 0, 0),
        1,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), img)


def main() -> None:
    draw([Path(p) for p in sys.argv[2:]], Path(sys.argv[1]))
    print(f"wrote {sys.argv[1]}")


if __name__ == "__main__":
    main()
