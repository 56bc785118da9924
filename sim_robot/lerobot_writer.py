"""Write demonstrations as a LeRobotDataset v3.0 (layout: :mod:`tacforcing.sim.lerobot_format`).

Episodes are packed into data files as LeRobot's writer does (:mod:`tacforcing.sim.lerobot_files`:
up to 100 MB a file, one row group each), with an episodes-table file beside each data file; every
file is written under a temporary name and renamed, then tasks, info and stats are rewritten the
same way. An interrupted recording resumes from the last whole episode (:meth:`LeRobotWriter.recorded`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tacforcing.sim import lerobot_files as files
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
        """Recorded episodes up to the first missing or damaged one (it and the rest are recorded
        again); the data file it was in is cut back to the episodes before it."""
        rows = fmt.read_episode_rows(self.root)
        good: list[dict[str, Any]] = []
        for place in dict.fromkeys(fmt.data_file_of(r) for r in rows):
            listed = [r for r in rows if fmt.data_file_of(r) == place]
            kept = self._intact(place, listed, len(good))
            good += listed[:kept]
            if kept < len(listed) or kept < len(files.row_groups(self.root / fmt.data_path(*place))):
                self._cut(place, listed[:kept], rows[len(good) :])
                break
        return good

    def _intact(self, place: tuple[int, int], listed: list[dict[str, Any]], first: int) -> int:
        """How many of ``listed`` (the rows of one data file) are whole, from the first."""
        path = self.root / fmt.data_path(*place)
        if listed and fmt.FRAMES_SHA not in listed[0]:  # one episode a file, checked as a file
            whole = path.exists() and sha256(path) == listed[0][fmt.FILE_SHA]
            return int(whole and len(listed) == 1 and listed[0]["episode_index"] == first)
        groups = files.row_groups(path)
        for k, row in enumerate(listed):
            if k >= len(groups) or row["episode_index"] != first + k or groups[k].num_rows != row["length"]:
                return k
            if files.frames_digest(groups[k]) != row[fmt.FRAMES_SHA]:
                return k
        return len(listed)

    def _cut(self, place: tuple[int, int], kept: list[dict[str, Any]], stale: list[dict[str, Any]]) -> None:
        """The data file of ``place`` back to its ``kept`` episodes; nothing listed of ``stale``."""
        path = self.root / fmt.data_path(*place)
        if kept and fmt.FRAMES_SHA in kept[0]:
            files.write_groups(path, files.row_groups(path)[: len(kept)])
        elif not kept:
            path.unlink(missing_ok=True)
        for row in stale:  # the table must not list what will be written again
            if fmt.data_file_of(row) != place:
                (self.root / fmt.data_path(*fmt.data_file_of(row))).unlink(missing_ok=True)
                (self.root / fmt.episodes_path(*fmt.data_file_of(row))).unlink(missing_ok=True)
        self._write_rows(place, kept)

    def _write_rows(self, place: tuple[int, int], rows: list[dict[str, Any]]) -> None:
        path = self.root / fmt.episodes_path(*place)
        if rows:
            _write_table(pa.Table.from_pylist(rows), path)
        else:
            path.unlink(missing_ok=True)

    def _place_for(self, row_keys: set[str]) -> tuple[int, int]:
        """The data file the next episode goes to: the last one while it has room and its rows
        have the same columns, else the next."""
        if not self.episodes:
            return 0, 0
        last = self.episodes[-1]
        place = fmt.data_file_of(last)
        same = fmt.FRAMES_SHA in last and set(last) == row_keys
        return (
            place if same and files.has_room(self.root / fmt.data_path(*place)) else files.next_file(*place)
        )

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
        frames = episode_table(arrays, index, first, task_index)
        row = {
            "episode_index": index,
            "tasks": [instruction],
            "length": n,
            "dataset_from_index": first,
            "dataset_to_index": first + n,
            fmt.OURS + "task": task,
            fmt.OURS + "seed": int(seed),
            fmt.OURS + "success": bool(info["success"]),
            fmt.OURS + "failure": info.get("failure") or "",
            fmt.OURS + "hidden": json.dumps(info.get("hidden", {})),
            fmt.FRAMES_SHA: files.frames_digest(frames),
        }
        stats = episode_stats(arrays, index, first, task_index)
        row.update(flat_stats(stats))
        keys = {
            *row,
            "data/chunk_index",
            "data/file_index",
            "meta/episodes/chunk_index",
            "meta/episodes/file_index",
        }
        chunk, file = self._place_for(keys)
        row |= {"data/chunk_index": chunk, "data/file_index": file}
        row |= {"meta/episodes/chunk_index": chunk, "meta/episodes/file_index": file}
        files.append(self.root / fmt.data_path(chunk, file), frames)  # the data first, then its table
        self._write_rows(
            (chunk, file), [*(r for r in self.episodes if fmt.data_file_of(r) == (chunk, file)), row]
        )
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
