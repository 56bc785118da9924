"""Read our LeRobot v3.0 folders back, one episode at a time (numpy + pyarrow; no lerobot, no torch).

:class:`LeRobotDemos` has the interface of the npz reader (:class:`tacforcing.sim.dataset.Dataset`):
``episodes`` (manifest-like entries: file, task, seed, success, failure, length, sha256, hidden)
and ``load(i)`` with the same arrays, so training reads either format. ``load_low_dim(i)`` reads
only the actions and proprio columns (normalisation statistics need no images).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tacforcing.sim import lerobot_files as files
from tacforcing.sim import lerobot_format as fmt
from tacforcing.sim.dataset import CorruptEpisodeError, sha256, unreadable_episodes
from tacforcing.sim.spec import CAMERAS, FINGERTIPS


def _decode_png(data: bytes) -> np.ndarray:
    import cv2  # the sim (or lerobot) extra

    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise CorruptEpisodeError("an image does not decode as PNG")
    return bgr[..., ::-1]


def _numeric(column: pa.ChunkedArray, shape: list[int]) -> np.ndarray:
    """A (nested) fixed-size-list column as a (T, *shape) float32 array."""
    values: pa.Array = column.combine_chunks()
    for _ in shape:
        values = values.flatten()
    return values.to_numpy(zero_copy_only=False).astype(np.float32).reshape(len(column), *shape)


def _images(column: pa.ChunkedArray) -> np.ndarray:
    return np.stack([_decode_png(cell["bytes"]) for cell in column.to_pylist()])


def _entry(row: dict[str, Any]) -> dict[str, Any]:
    return {
        "file": fmt.data_path(*fmt.data_file_of(row)),
        "episode_index": row["episode_index"],
        "packed": fmt.FRAMES_SHA in row,  # its checksum covers its rows, not the file
        "task": row[fmt.OURS + "task"],
        "seed": row[fmt.OURS + "seed"],
        "success": row[fmt.OURS + "success"],
        "failure": row[fmt.OURS + "failure"] or None,
        "hidden": json.loads(row[fmt.OURS + "hidden"]),
        "length": row["length"],
        "sha256": fmt.checksum(row),
        "instruction": row["tasks"][0],
    }


@dataclass
class LeRobotDemos:
    root: Path
    episodes: list[dict[str, Any]]
    features: dict[str, dict[str, Any]]

    def __len__(self) -> int:
        return len(self.episodes)

    def _table(self, index: int, columns: list[str]) -> pa.Table:
        entry = self.episodes[index]
        path = self.root / entry["file"]
        if not path.exists():
            raise CorruptEpisodeError(f"{path}: missing (episode {index}, seed {entry['seed']})")
        if not entry["packed"] and sha256(path) != entry["sha256"]:
            raise CorruptEpisodeError(f"{path}: checksum mismatch (truncated or altered file)")
        wanted = list(dict.fromkeys([*columns, *files.DIGEST_COLUMNS])) if entry["packed"] else columns
        try:  # the episode's own row group of a packed file (parquet skips the others)
            table = pq.read_table(
                path, columns=wanted, filters=[("episode_index", "==", entry["episode_index"])]
            )
        except (OSError, pa.ArrowInvalid) as exc:
            raise CorruptEpisodeError(f"{path}: checksum mismatch (unreadable: {exc})") from None
        if table.num_rows != entry["length"]:
            raise CorruptEpisodeError(f"{path}: {table.num_rows} frames != episodes table {entry['length']}")
        if entry["packed"] and files.frames_digest(table) != entry["sha256"]:
            raise CorruptEpisodeError(f"{path}: checksum mismatch in episode {index} (altered rows)")
        return table.select(columns)

    def _shape(self, key: str) -> list[int]:
        return list(self.features[key]["shape"])

    def load_low_dim(self, index: int) -> dict[str, np.ndarray]:
        """Actions and proprio of episode ``index`` (no images, no touch)."""
        t = self._table(index, [fmt.ACTION, fmt.STATE])
        return {
            "actions": _numeric(t[fmt.ACTION], self._shape(fmt.ACTION)),
            "proprio": _numeric(t[fmt.STATE], self._shape(fmt.STATE)),
        }

    def load(self, index: int) -> dict[str, Any]:
        """Episode ``index`` as the npz reader returns it: images (T, cams, h, w, 3) uint8, proprio,
        actions, tactile (T, M, C, h, w) float32, instruction, success."""
        t = self._table(index, [*fmt.CAMERA_KEYS, fmt.STATE, fmt.ACTION, *fmt.TACTILE_KEYS])
        entry = self.episodes[index]
        return {
            "images": np.stack([_images(t[fmt.camera_key(c)]) for c in CAMERAS], axis=1),
            "proprio": _numeric(t[fmt.STATE], self._shape(fmt.STATE)),
            "actions": _numeric(t[fmt.ACTION], self._shape(fmt.ACTION)),
            "tactile": np.stack(
                [_numeric(t[fmt.tactile_key(f)], self._shape(fmt.tactile_key(f))) for f in FINGERTIPS], axis=1
            ),
            "instruction": entry["instruction"],
            "success": bool(entry["success"]),
        }

    def verify(self) -> list[str]:
        """Check every episode; one message per bad one (empty when all are sound)."""
        return unreadable_episodes(self.load, len(self))


def open_lerobot(root: str | os.PathLike) -> LeRobotDemos:
    """The episodes of a LeRobot v3.0 folder written by :mod:`tacforcing.sim.lerobot_writer`."""
    root = Path(root)
    if not fmt.is_lerobot_dataset(root):
        raise FileNotFoundError(f"{root}: no meta/info.json of a LeRobot v3 dataset")
    info = json.loads((root / fmt.INFO_PATH).read_text())
    rows = fmt.read_episode_rows(root)
    if any(fmt.FRAMES_SHA not in r and fmt.FILE_SHA not in r for r in rows):
        raise ValueError(f"{root}: a LeRobot dataset not recorded by tacforcing (no tacforcing/ columns)")
    return LeRobotDemos(root, [_entry(r) for r in rows], info["features"])
