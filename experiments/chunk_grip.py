"""A policy's planned grip beside the expert's, chunk by chunk, on held-out expert episodes.

    python -m experiments.chunk_grip CHECKPOINT [--task lift_can] [--episodes 6] [--seed0 400000]

Each block-aligned chunk of the reactive expert's episodes is replayed open loop through the
streaming policy with the touch the expert felt (as the offline metrics replay it), and the right
thumb's closure command is printed at a few steps of the chunk next to the expert's. A policy that
reads its streamed touch holds the grip where the expert holds it and closes where the expert
closes; one that plays a touch-free schedule closes at the same steps whatever the touch says.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from experiments.offline_metrics import expert_chunks, stream_chunk

RH_THUMB = 14  # the right thumb's closure in the action layout (experiments.grip_trace)
STEPS = (0, 2, 4, 9, 19, 29, 49)  # steps of the chunk shown


def grip_rows(policy: object, chunks: list, steps: Sequence[int] = STEPS) -> list[dict[str, object]]:
    """Per chunk: seed, start, the policy's and the expert's thumb closure (mm) at ``steps``."""
    rows = []
    for c in chunks:
        own = stream_chunk(policy, c, c.touch).reshape(len(c.actions), -1)
        idx = [s for s in steps if s < len(c.actions)]
        rows.append(
            {
                "seed": c.seed,
                "start": c.start,
                "policy_mm": [round(float(v) * 1e3, 1) for v in own[idx, RH_THUMB]],
                "expert_mm": [round(float(v) * 1e3, 1) for v in c.actions[idx, RH_THUMB]],
            }
        )
    return rows


def main(argv: Sequence[str] | None = None) -> None:
    from tacforcing.server.evaluation.rollout import load_policy

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--task", default="lift_can")
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--seed0", type=int, default=400_000)
    args = parser.parse_args(argv)
    policy = load_policy(args.checkpoint)
    cfg = policy.config
    seeds = range(args.seed0, args.seed0 + args.episodes)
    chunks = expert_chunks(args.task, seeds, cfg.num_blocks, cfg.block_size, cfg.image_size[0])
    print(f"right thumb closure (mm) at chunk steps {list(STEPS)}: policy | expert")
    for r in grip_rows(policy, chunks):
        print(f"seed {r['seed']} start {r['start']:3d}: {r['policy_mm']} | {r['expert_mm']}")


if __name__ == "__main__":
    main()
