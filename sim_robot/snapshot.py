"""A picture of every task: top and wrist cameras plus the four fingertip depth maps, mid-grasp.

    python -m tacforcing.sim.snapshot sim_robot/figures/tasks.png [--size 192] [--step 30]

The expert drives each task for ``--step`` control steps; then the frames are rendered and the
tactile depth maps drawn as heat maps under them (black = no contact).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tacforcing.sim import TASKS, make_env, make_expert


def _heat(depth: np.ndarray, size: int) -> np.ndarray:
    import cv2

    scaled = np.clip(depth / max(float(depth.max()), 1e-6), 0, 1) if depth.max() > 0 else depth
    img = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)
    img[depth <= 0] = 0
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_NEAREST)


def task_panel(task: str, size: int, step: int) -> np.ndarray:
    import cv2

    env = make_env(task, seed=0, image_size=size, render=False)
    expert = make_expert(task, env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(step):
        obs, _, term, trunc, _ = env.step(expert.act(obs))
        if term or trunc:
            break
    frames = env.camera_frames()
    cams = np.concatenate([cv2.cvtColor(frames[c], cv2.COLOR_RGB2BGR) for c in ("top", "left_wrist", "right_wrist")], 1)
    tile = size * 3 // 4
    maps = np.concatenate([_heat(obs["tactile"][m, 0], tile) for m in range(4)], 1)
    maps = cv2.copyMakeBorder(maps, 0, 0, 0, cams.shape[1] - maps.shape[1], cv2.BORDER_CONSTANT, value=(255, 255, 255))
    panel = np.concatenate([cams, maps], 0)
    label = f"{task}: top | left wrist | right wrist; depth: lh thumb, lh index, rh thumb, rh index"
    head = np.full((28, panel.shape[1], 3), 255, np.uint8)
    cv2.putText(head, label, (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    env.close()
    return np.concatenate([head, panel], 0)


def main() -> None:
    import cv2

    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("out", type=Path)
    p.add_argument("--size", type=int, default=192)
    p.add_argument("--step", type=int, default=30)
    args = p.parse_args()
    img = np.concatenate([task_panel(t, args.size, args.step) for t in TASKS], 0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), img)
    print(f"wrote {args.out} ({img.shape[1]}×{img.shape[0]})")


if __name__ == "__main__":
    main()
