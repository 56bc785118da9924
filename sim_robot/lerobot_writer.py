"""Write demonstrations as a LeRobotDataset v3.0 (layout: :mod:`tacforcing.sim.lerobot_format`).

One data file and one episodes-table file per episode (``meta/episodes`` may hold many files),
each written under a temporary name and renamed, then tasks, info and stats are rewritten the same
way: appending an episode costs the same at the 1st and the 1000th, and an interrupted recording
resumes from the last whole episode (:meth:`LeRobotWriter.recorded`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tacforcing.sim import lerobot_format as fmt
from tacforcing.sim.dataset import sha256
from tacforcing.sim.lerobot_stats import episode_stats, flat_stats, from_row, merge, to_json
from tacforcing.sim.spec import CAMERAS, FINGERTIPS, SPEC

_IMAGE = pa.struct([("bytes", pa.binary()), ("path", pa.string())])  # HF datasets' Image() storage


def _png(rgb: np.ndarray) -> bytes:
    import cv2  # the sim (or lerobot) extra

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))  # OpenCV writes BGR
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def _images(frames: np.ndarray) -> pa.Array:
    return pa.array([{"bytes": _png(f), "path": None} for f in frames], type=_IMAGE)


def _fixed(array: np.ndarray) -> pa.Array:
    """(T, d1, …) float32 as nested fixed-size lists: HF ``Sequence``/``ArrayND`` columns."""
    out: pa.Array = pa.array(np.ascontiguousarray(array, np.float32).reshape(-1))
    for size in reversed(array.shape[1:]):
        out = pa.FixedSizeListArray.from_arrays(out, size)
    return out


def _write_table(table: pa.Table, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="snappy")
    os.replace(tmp, path)


def _tasks_table(tasks: dict[str, int]) -> pa.Table:
    """``meta/tasks.parquet`` as pandas writes it (LeRobot reads it with pandas: the task is the index)."""
    names = sorted(tasks, key=tasks.get)  # type: ignore[arg-type]
    table = pa.table({"task_index": pa.array([tasks[n] for n in names], pa.int64()), "task": names})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


def episode_table(
    arrays: dict[str, np.ndarray], episode_index: int, first_index: int, task_index: int
) -> pa.Table:
    """One episode's frames (the arrays of ``collect.record_episode``) as LeRobot columns."""
    n = len(arrays["actions"])
    columns: dict[str, pa.Array] = {
        fmt.camera_key(c): _images(arrays["images"][:, i]) for i, c in enumerate(CAMERAS)
    }
    columns[fmt.STATE] = _fixed(arrays["proprio"])
    columns[fmt.ACTION] = _fixed(arrays["actions"])
    for i, tip in enumerate(FINGERTIPS):
        columns[fmt.tactile_key(tip)] = _fixed(arrays["tactile"][:, i])
    frame = np.arange(n, dtype=np.int64)
    columns["timestamp"] = pa.array((frame / SPEC.control_hz).astype(np.float32))
    columns["frame_index"] = pa.array(frame)
    columns["episode_index"] = pa.array(np.full(n, episode_index, np.int64))
    columns["index"] = pa.array(first_index + frame)
    columns["task_index"] = pa.array(np.full(n, task_index, np.int64))
    return pa.table(columns)


class LeRobotWriter:
    """Appends episodes to a LeRobot v3.0 folder (new or partly recorded)."""

    def __init__(self, root: str | os.PathLike, image_size: int) -> None:
        self.root = Path(root)
        self.features = fmt.features(image_size)
        info_path = self.root / fmt.INFO_PATH
        if info_path.exists():
            known = json.loads(info_path.read_text())["features"]
            if known != self.features:
                raise ValueError(
                    f"{self.root}: recorded with other features (camera size?); use a new folder"
                )
        self.episodes = self._intact_prefix()
        self.stats: dict[str, dict[str, np.ndarray]] = {}
        for row in self.episodes:
            self.stats = merge(self.stats, from_row(row))
        tasks_path = self.root / fmt.TASKS_PATH
        table = (
            pq.read_table(tasks_path).to_pydict() if tasks_path.exists() else {"task": [], "task_index": []}
        )
        self.tasks: dict[str, int] = dict(zip(table["task"], table["task_index"], strict=True))

    def _intact_prefix(self) -> list[dict[str, Any]]:
        """Recorded episodes up to the first missing or damaged data file (those are recorded again)."""
        rows = fmt.read_episode_rows(self.root)
        for i, row in enumerate(rows):
            data = self.root / fmt.data_path(row["episode_index"])
            if row["episode_index"] != i or not data.exists() or sha256(data) != row[fmt.OURS + "sha256"]:
                for stale in rows[i:]:  # the table must not list what will be written again
                    (self.root / fmt.episodes_path(stale["episode_index"])).unlink(missing_ok=True)
                return rows[:i]
        return rows

    def recorded(self) -> set[tuple[str, int]]:
        """(task, seed) of every episode already in the folder."""
        return {(e[fmt.OURS + "task"], e[fmt.OURS + "seed"]) for e in self.episodes}

    def add(
        self, arrays: dict[str, np.ndarray], task: str, seed: int, info: dict[str, Any]
    ) -> dict[str, Any]:
        """Write one episode (data file, then the metadata); returns its episodes-table row."""
        index = len(self.episodes)
        instruction = str(arrays["instruction"])
        task_index = self.tasks.setdefault(instruction, len(self.tasks))
        first = self.episodes[-1]["dataset_to_index"] if self.episodes else 0
        n = len(arrays["actions"])
        path = self.root / fmt.data_path(index)
        _write_table(episode_table(arrays, index, first, task_index), path)
        row = {
            "episode_index": index,
            "tasks": [instruction],
            "length": n,
            "data/chunk_index": index // fmt.CHUNK_SIZE,
            "data/file_index": index % fmt.CHUNK_SIZE,
            "dataset_from_index": first,
            "dataset_to_index": first + n,
            "meta/episodes/chunk_index": index // fmt.CHUNK_SIZE,
            "meta/episodes/file_index": index % fmt.CHUNK_SIZE,
            fmt.OURS + "task": task,
            fmt.OURS + "seed": int(seed),
            fmt.OURS + "success": bool(info["success"]),
            fmt.OURS + "failure": info.get("failure") or "",
            fmt.OURS + "hidden": json.dumps(info.get("hidden", {})),
            fmt.OURS + "sha256": sha256(path),
        }
        stats = episode_stats(arrays, index, first, task_index)
        row.update(flat_stats(stats))
        _write_table(pa.Table.from_pylist([row]), self.root / fmt.episodes_path(index))
        self.episodes.append(row)
        self.stats = merge(self.stats, stats)
        self._write_meta()
        return row

    def _write_meta(self) -> None:
        _write_table(_tasks_table(self.tasks), self.root / fmt.TASKS_PATH)
        frames = self.episodes[-1]["dataset_to_index"] if self.episodes else 0
        meta = fmt.info(self.features, len(self.episodes), frames, len(self.tasks))
        fmt.write_json(self.root / fmt.INFO_PATH, meta)
        fmt.write_json(self.root / fmt.STATS_PATH, to_json(self.stats))
