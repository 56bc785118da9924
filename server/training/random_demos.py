"""Random demonstrations in the simulator's on-disk format: for tests and throughput benchmarks
(training cost does not depend on what the pixels show)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_random_demos(
    root: str | Path,
    episodes: int = 3,
    length: int = 30,
    image_size: int = 16,
    seed: int = 0,
    instruction: str = "lift the can",
) -> str:
    from tacforcing.sim.dataset import FORMAT, save_episode, write_manifest
    from tacforcing.sim.spec import SPEC

    rng, root = np.random.default_rng(seed), Path(root)
    m, c, h, w = SPEC.tactile_shape
    entries = []
    for i in range(episodes):
        arrays = {
            "images": rng.integers(
                0, 255, (length, len(SPEC.cameras), image_size, image_size, 3), dtype=np.uint8
            ),
            "proprio": rng.standard_normal((length, SPEC.proprio_dim)).astype(np.float32),
            "actions": rng.standard_normal((length, SPEC.action_dim)).astype(np.float32),
            "tactile": (rng.random((length, m, c, h, w)) * 1e-3).astype(np.float32),
            "instruction": np.array(instruction),
            "success": np.array(True),
        }
        rel = f"lift_can/ep_{i}.npz"
        entries.append(
            {
                "file": rel,
                "task": "lift_can",
                "seed": i,
                "hidden": {},
                "success": True,
                "failure": None,
                "length": length,
                "sha256": save_episode(root, rel, arrays),
            }
        )
    write_manifest(root, {"format": FORMAT, "episodes": entries})
    return str(root)
