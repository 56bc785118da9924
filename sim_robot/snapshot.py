"""A picture of every task: top and wrist cameras plus the four fingertips' touch, mid-task.

    python -m tacforcing.sim.snapshot sim_robot/figures/tasks.png [--size 192] [--step 40]

The expert drives each task for ``--step`` control steps; then the frames are rendered and, under
them, each fingertip's normal-force map and its shear magnitude map as heat maps (each scaled to its
own maximum, written in the tile; black = nothing felt).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tacforcing.sim import TASKS, make_env, make_expert


def _heat(values: np.ndarray, size: int, unit: str) -> np.ndarray:
    import cv2

    values = values.T[::-1]  # rows: the pad's y axis, up; columns: its x axis
    peak = float(values.max())
    scaled = np.clip(values / peak, 0, 1) if peak > 1e-4 else np.zeros_like(values)
    img = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)
    img[scaled <= 0.02] = 0
    img = cv2.resize(img, (size, size), interpolation=cv2.INTER_NEAREST)
    if peak > 1e-4:
        cv2.putText(
            img, f"{peak * 1000:.0f} m{unit}", (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 255), 1
        )
    return img


def task_panel(task: str, size: int, step: int) -> np.ndarray:
    import cv2

    env = make_env(task, seed=0, image_size=size, render=False)
    env.unwrapped.tactile_noise = False  # the picture shows the contact, not the sensor noise
    expert = make_expert(task, env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(step):
        obs, _, term, trunc, _ = env.step(expert.act(obs))
        if term or trunc:
            break
    frames = env.camera_frames()
    cams = np.concatenate(
        [cv2.cvtColor(frames[c], cv2.COLOR_RGB2BGR) for c in ("top", "left_wrist", "right_wrist")], 1
    )
    tile = size * 3 // 4
    touch = obs["tactile"]
    normal = np.concatenate([_heat(touch[m, 0], tile, "N") for m in range(4)], 1)
    shear = np.concatenate([_heat(np.hypot(touch[m, 1], touch[m, 2]), tile, "N") for m in range(4)], 1)
    maps = np.concatenate([normal, shear], 0)
    maps = cv2.copyMakeBorder(
        maps, 0, 0, 0, cams.shape[1] - maps.shape[1], cv2.BORDER_CONSTANT, value=(255, 255, 255)
    )
    panel = np.concatenate([cams, maps], 0)
    label = f"{task}: top | left wrist | right wrist; normal / shear per taxel: lh thumb, lh index, rh thumb, rh index"
    head = np.full((28, panel.shape[1], 3), 255, np.uint8)
    cv2.putText(head, label, (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    env.close()
    return np.concatenate([head, panel], 0)


def main() -> None:
    import cv2

    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("out", type=Path)
    p.add_argument("--size", type=int, default=192)
    p.add_argument("--step", type=int, default=40)
    args = p.parse_args()
    img = np.concatenate([task_panel(t, args.size, args.step) for t in TASKS], 0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), img)
    print(f"wrote {args.out} ({img.shape[1]}×{img.shape[0]})")


if __name__ == "__main__":
    main()
