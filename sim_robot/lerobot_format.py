"""The LeRobotDataset v3.0 layout our demonstrations are written in (numpy + pyarrow; no lerobot).

Layout of DIR (LeRobot's ``codebase_version`` "v3.0", ``lerobot/datasets/utils.py``):
  meta/info.json                          fps, features, totals, path templates
  meta/stats.json                         per feature: min, max, mean, std, count, q01-q99 over every frame
  meta/tasks.parquet                      task (the instruction; the pandas index) -> task_index
  meta/episodes/chunk-CCC/file-FFF.parquet one row per episode of the data file of the same name:
                                          episode_index, tasks, length, data/chunk_index, data/file_index,
                                          dataset_from_index, dataset_to_index, stats/<feature>/<stat>,
                                          and ours: tacforcing/task, /seed, /success, /failure, /hidden,
                                          /frames_sha256 (of the episode's rows; older folders: /sha256,
                                          of its one-episode data file)
  data/chunk-CCC/file-FFF.parquet         episodes packed up to 100 MB a file, one row group each
                                          (sim_robot/lerobot_files.py); folders recorded before packing
                                          hold one episode a file
Frame t of an episode is the observation before action t, as in the npz format (sim_robot/dataset.py).
Cameras are ``image`` features (PNG bytes in the parquet, HF ``Image`` struct), not videos: 32-64 px
frames, and no video codec to install. The four fingertip maps are one feature each.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from tacforcing.sim.spec import ACTION_NAMES, CAMERAS, FINGERTIPS, PROPRIO_NAMES, SPEC, TACTILE_CHANNELS

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "tacforcing_sim_dual_hand"
CHUNK_SIZE = 1000  # files per chunk folder, LeRobot's default
INFO_PATH, STATS_PATH, TASKS_PATH = "meta/info.json", "meta/stats.json", "meta/tasks.parquet"
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_DIR, DATA_PATH = "meta/episodes", "data/" + CHUNK_FILE
STATE, ACTION = "observation.state", "action"
# Columns of our own in the episodes table (LeRobot keeps columns it does not know).
OURS = "tacforcing/"


def camera_key(camera: str) -> str:
    return f"observation.images.{camera}"


def tactile_key(fingertip: str) -> str:
    return f"observation.tactile.{fingertip}"


CAMERA_KEYS = tuple(camera_key(c) for c in CAMERAS)
TACTILE_KEYS = tuple(tactile_key(f) for f in FINGERTIPS)
INDEX_FEATURES = {  # LeRobot's DEFAULT_FEATURES
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}


FRAMES_SHA, FILE_SHA = OURS + "frames_sha256", OURS + "sha256"  # an episode's checksum, new and old


def data_path(chunk: int, file: int) -> str:
    return "data/" + CHUNK_FILE.format(chunk_index=chunk, file_index=file)


def episodes_path(chunk: int, file: int) -> str:
    return f"{EPISODES_DIR}/" + CHUNK_FILE.format(chunk_index=chunk, file_index=file)


def data_file_of(row: dict[str, Any]) -> tuple[int, int]:
    """(chunk, file) of the data file that holds the episode of an episodes-table row."""
    return int(row["data/chunk_index"]), int(row["data/file_index"])


def checksum(row: dict[str, Any]) -> str:
    return row.get(FRAMES_SHA) or row[FILE_SHA]


def read_episode_rows(root: Path) -> list[dict[str, Any]]:
    """Every row of the episodes table (all its files), in episode order."""
    import pyarrow.parquet as pq

    files = sorted((root / EPISODES_DIR).glob("chunk-*/file-*.parquet"))
    rows = [row for f in files for row in pq.read_table(f).to_pylist()]
    return sorted(rows, key=lambda r: r["episode_index"])


def features(image_size: int, tactile_res: int = SPEC.tactile_shape[-1]) -> dict[str, dict[str, Any]]:
    """LeRobot's feature dict for our cameras, proprio, actions and fingertip maps."""
    image = {"dtype": "image", "shape": [image_size, image_size, 3], "names": ["height", "width", "channels"]}
    out: dict[str, dict[str, Any]] = {key: dict(image) for key in CAMERA_KEYS}
    out[STATE] = {"dtype": "float32", "shape": [len(PROPRIO_NAMES)], "names": list(PROPRIO_NAMES)}
    out[ACTION] = {"dtype": "float32", "shape": [len(ACTION_NAMES)], "names": list(ACTION_NAMES)}
    tactile = [len(TACTILE_CHANNELS), tactile_res, tactile_res]
    for key in TACTILE_KEYS:  # channels in TACTILE_CHANNELS order (normal, shear x/y, slip x/y)
        out[key] = {"dtype": "float32", "shape": tactile, "names": ["channel", "height", "width"]}
    return {**out, **INDEX_FEATURES}


def info(feats: dict[str, dict[str, Any]], episodes: int, frames: int, tasks: int) -> dict[str, Any]:
    """``meta/info.json`` (LeRobot's ``DatasetInfo``)."""
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "chunks_size": CHUNK_SIZE,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": SPEC.control_hz,
        "splits": {"train": f"0:{episodes}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": feats,
    }


def is_lerobot_dataset(root: str | os.PathLike) -> bool:
    path = Path(root) / INFO_PATH
    if not path.exists():
        return False
    return str(json.loads(path.read_text()).get("codebase_version", "")).startswith("v3")


def write_json(path: Path, obj: Any) -> None:
    """Atomically: a crash leaves the old file or the new one, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)
