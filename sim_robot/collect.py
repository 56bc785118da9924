"""Record scripted-expert demonstrations to the dataset format (resumable)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from tacforcing.client.progress import Progress
from tacforcing.sim.dart import ExecutionNoise, NoisyExecution, check_resume_noise
from tacforcing.sim.dataset import read_manifest, save_episode, sha256, write_manifest
from tacforcing.sim.spec import CAMERAS, SPEC
from tacforcing.sim.workers import check_workers, ordered_map


def record_episode(env: Any, expert: Any, seed: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Run the expert for one episode; arrays per control step plus the final info."""
    obs, info = env.reset(seed=seed)
    expert.reset()
    steps: dict[str, list] = {"images": [], "proprio": [], "actions": [], "tactile": []}
    done = False
    while not done:
        action = expert.act(obs)
        steps["images"].append(np.stack([obs["images"][c] for c in CAMERAS]))
        steps["proprio"].append(obs["proprio"])
        steps["tactile"].append(obs["tactile"])
        steps["actions"].append(action)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    arrays = {k: np.stack(v) for k, v in steps.items()}
    arrays["instruction"] = np.array(obs["instruction"])
    arrays["success"] = np.array(info["success"])
    return arrays, info


def _done_files(root: Path, manifest: dict[str, Any]) -> set[str]:
    """Manifest entries whose file is present and intact (a damaged one is recorded again)."""
    ok = set()
    for e in manifest["episodes"]:
        path = root / e["file"]
        if path.exists() and sha256(path) == e["sha256"]:
            ok.add(e["file"])
    return ok


def collect(
    tasks: list[str],
    episodes: int,
    out: str,
    seed: int = 0,
    image_size: int = SPEC.image_size,
    progress: bool = True,
    noise: ExecutionNoise | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """Record `episodes` per task into `out`; skips episodes already recorded there. With an active
    `noise` the simulator executes the expert's commands plus that noise (DART, sim_robot/dart.py).
    ``workers`` > 1 records in that many processes (sim_robot/workers.py): the same files and manifest."""
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(root)
    done = _done_files(root, manifest)
    manifest["episodes"] = [e for e in manifest["episodes"] if e["file"] in done]
    check_resume_noise(manifest, noise)
    noise = noise if noise is not None and noise.active else None
    if noise is not None:
        manifest["execution_noise"] = noise.record()
    jobs = [(t, seed + i) for t in tasks for i in range(episodes) if f"{t}/ep_{seed + i:06d}.npz" not in done]
    for entry in _recorded(jobs, root, image_size, progress, noise, workers):
        manifest["episodes"].append(entry)
        write_manifest(root, manifest)  # after every episode: an interrupted run resumes from here
    return manifest


def _recorded(
    jobs: list[tuple[str, int]],
    root: Path,
    image_size: int,
    progress: bool,
    noise: ExecutionNoise | None,
    workers: int,
) -> Iterator[dict[str, Any]]:
    """Each job's manifest entry, in job order, once its file is written (here or by a worker)."""
    if check_workers(workers) == 1:
        for task, ep_seed, arrays, info in record_jobs(jobs, image_size, progress, noise):
            yield _saved(root, task, ep_seed, arrays, info, noise)
        return
    bar = Progress(len(jobs), enabled=progress, unit="episodes", every=1)
    try:
        for entry in ordered_map(_worker_job, jobs, workers, _worker_setup, (str(root), image_size, noise)):
            yield entry
            outcome = "success" if entry["success"] else f"failed ({entry['failure']})"
            bar.update(1, f"{entry['task']} seed {entry['seed']}: {outcome}")
    finally:
        bar.close()


def _saved(
    root: Path,
    task: str,
    ep_seed: int,
    arrays: dict[str, np.ndarray],
    info: dict[str, Any],
    noise: ExecutionNoise | None,
) -> dict[str, Any]:
    """Write one episode's file; its manifest entry."""
    rel = f"{task}/ep_{ep_seed:06d}.npz"
    digest = save_episode(root, rel, arrays)
    return {
        "file": rel,
        "task": task,
        "seed": ep_seed,
        "hidden": info["hidden"],
        "success": info["success"],
        "failure": info["failure"],
        "length": int(len(arrays["actions"])),
        "sha256": digest,
        **({"execution_noise": noise.record()} if noise is not None else {}),
    }


_WORKER: dict[str, Any] = {}  # a worker process's folder, camera size, noise and scenes


def _worker_setup(root: str, image_size: int, noise: ExecutionNoise | None) -> None:
    _WORKER.update(root=Path(root), image_size=image_size, noise=noise, envs={})


def _worker_job(job: tuple[str, int]) -> dict[str, Any]:
    """Record and write one episode in a worker; its manifest entry (the arrays stay there)."""
    task, ep_seed = job
    envs = _WORKER["envs"]
    if task not in envs:
        envs[task] = _scene(task, _WORKER["image_size"], _WORKER["noise"])
    arrays, info = record_episode(*envs[task], seed=ep_seed)
    return _saved(_WORKER["root"], task, ep_seed, arrays, info, _WORKER["noise"])


def _scene(task: str, image_size: int, noise: ExecutionNoise | None) -> tuple[Any, Any]:
    """(the environment the expert's commands run in, the expert) for one task."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, image_size=image_size)
    run_env = env if noise is None else NoisyExecution(env, noise)  # the expert sees env
    return run_env, make_expert(task, env)


def record_jobs(
    jobs: list[tuple[str, int]], image_size: int, progress: bool, noise: ExecutionNoise | None = None
) -> Iterator[tuple[str, int, dict[str, np.ndarray], dict[str, Any]]]:
    """(task, seed, arrays, info) for each (task, seed) job, one environment per task, with a
    progress line per episode; the caller stores each before the next is recorded."""
    bar = Progress(len(jobs), enabled=progress, unit="episodes", every=1)  # a line per episode, with ETA
    envs: dict[str, Any] = {}
    try:
        for task, ep_seed in jobs:
            if task not in envs:
                envs[task] = _scene(task, image_size, noise)
            arrays, info = record_episode(*envs[task], seed=ep_seed)
            yield task, ep_seed, arrays, info
            outcome = "success" if info["success"] else f"failed ({info['failure']})"
            bar.update(1, f"{task} seed {ep_seed}: {outcome}")
    finally:
        bar.close()
        for env, _ in envs.values():
            env.close()
