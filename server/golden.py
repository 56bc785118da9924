"""Golden numerics of the shipped checkpoint: a fixed-seed chunk for a fixed observation.

    python -m tacforcing.server.golden --write tests/golden/demo_block.npz   # after retraining it
    python -m tacforcing.server.golden --check tests/golden/demo_block.npz   # what the test does

The observation is built from the checkpoint's own config (shapes, cameras, tactile map; the last
commanded action for a model that reads it, so chunk-start continuity is pinned too), so a
retrained checkpoint with other shapes needs only the ``--write`` above. Runs on the CPU, one thread.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

OBS_SEED, NOISE_SEED = 0, 1234
TOLERANCE = 1e-6


def golden_chunk(checkpoint: Path | None = None) -> dict[str, np.ndarray]:
    """Every block of one chunk (start + K−1 pushes), stacked (K, B, d_a), plus the model id."""
    import torch

    from tacforcing.server.assets import demo_checkpoint
    from tacforcing.server.model import TacForcingPolicy, fake_observation, load_checkpoint, model_id

    torch.set_num_threads(1)
    folder = checkpoint or demo_checkpoint()
    model, norm, _ = load_checkpoint(folder, "cpu")
    policy = TacForcingPolicy(model, norm, "cpu", model_id=model_id(folder))
    rng = np.random.default_rng(OBS_SEED)
    obs, tactile = fake_observation(policy.config, rng)
    if policy.config.reads_last_action:  # a later chunk's start: the target the robot holds
        obs["last_action"] = np.asarray(norm.action_mean, np.float32) + 0.1 * np.asarray(
            norm.action_std, np.float32
        )
    state, block = policy.start(obs, tactile, NOISE_SEED)
    blocks = [block]
    for _ in range(policy.config.num_blocks - 1):
        state, block = policy.step(state, fake_observation(policy.config, rng)[1])
        blocks.append(block)
    return {"blocks": np.stack(blocks).astype(np.float32), "model_id": np.array(policy.model_id)}


def drift(stored: dict[str, np.ndarray], fresh: dict[str, np.ndarray]) -> str | None:
    """Why ``fresh`` does not match ``stored`` (None when it does, to :data:`TOLERANCE`)."""
    if str(stored["model_id"]) != str(fresh["model_id"]):
        return (
            f"checkpoint {fresh['model_id']} is not the one the golden file pins ({stored['model_id']}): "
            "regenerate it (see this module's docstring)"
        )
    if stored["blocks"].shape != fresh["blocks"].shape:
        return f"block shape {fresh['blocks'].shape} != golden {stored['blocks'].shape}"
    worst = float(np.max(np.abs(stored["blocks"] - fresh["blocks"])))
    return None if worst <= TOLERANCE else f"actions drifted by {worst:.3g} (> {TOLERANCE:g})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tacforcing.server.golden",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", type=Path, help="write the golden .npz here")
    action.add_argument("--check", type=Path, help="compare against this golden .npz")
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped demo checkpoint")
    args = parser.parse_args(argv)
    fresh = golden_chunk(args.checkpoint)
    if args.write:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.write, **fresh)
        print(f"wrote {args.write}: blocks {fresh['blocks'].shape}, model {fresh['model_id']}")
        return 0
    with np.load(args.check) as stored:
        problem = drift(dict(stored), fresh)
    print(problem or "golden numerics match")
    return 1 if problem else 0


if __name__ == "__main__":
    sys.exit(main())
