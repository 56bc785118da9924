"""`tacforcing collect --format lerobot`, and the export of recorded npz demonstrations to LeRobot v3.

    python -m tacforcing.sim.lerobot_collect SRC_NPZ_DIR DST_DIR     # export existing demonstrations

Both write through :class:`~tacforcing.sim.lerobot_writer.LeRobotWriter` and resume: episodes
already in the destination (same task and seed, intact data file) are not written again.
"""

from __future__ import annotations

import argparse
from typing import Any

from tacforcing.client.progress import Progress
from tacforcing.sim.collect import record_jobs
from tacforcing.sim.dataset import open_dataset
from tacforcing.sim.lerobot_writer import LeRobotWriter
from tacforcing.sim.spec import SPEC


def collect_lerobot(
    tasks: list[str],
    episodes: int,
    out: str,
    seed: int = 0,
    image_size: int = SPEC.image_size,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Record ``episodes`` per task into the LeRobot folder ``out``; returns its episodes table."""
    writer = LeRobotWriter(out, image_size)
    done = writer.recorded()
    jobs = [(t, seed + i) for t in tasks for i in range(episodes) if (t, seed + i) not in done]
    for task, ep_seed, arrays, info in record_jobs(jobs, image_size, progress):
        writer.add(arrays, task, ep_seed, info)
    return writer.episodes


def export_npz(src: str, dst: str, progress: bool = True) -> list[dict[str, Any]]:
    """Write the npz demonstrations of ``src`` (manifest + episodes) as a LeRobot folder ``dst``."""
    dataset = open_dataset(src)
    image_size = None
    writer: LeRobotWriter | None = None
    bar = Progress(len(dataset), enabled=progress, unit="episodes")
    for i, entry in enumerate(dataset.episodes):
        arrays = dataset.load(i)
        if writer is None:
            image_size = int(arrays["images"].shape[2])
            writer = LeRobotWriter(dst, image_size)
            done = writer.recorded()
        if (entry["task"], entry["seed"]) not in done:
            writer.add(arrays, entry["task"], entry["seed"], entry)
        bar.update(1)
    bar.close()
    return [] if writer is None else writer.episodes


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="export npz demonstrations as a LeRobotDataset v3.0")
    p.add_argument("src", help="a demo folder written by `tacforcing collect` (manifest.json)")
    p.add_argument("dst", help="the LeRobot folder to write (resumes)")
    args = p.parse_args(argv)
    rows = export_npz(args.src, args.dst)
    print(f"{len(rows)} episodes in {args.dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
