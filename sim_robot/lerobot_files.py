"""Data files that hold many episodes, as LeRobot's writer packs them (one row group per episode).

An episode is appended to the open data file until that file reaches ``DATA_FILE_MB``; the file is
rewritten under a temporary name and renamed, so a crash leaves the old file or the new one. Each
episode's checksum covers its own rows (:func:`frames_digest`), not the file, which later appends
change; a resume keeps the episodes whose row groups still match and cuts the file back to them.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tacforcing.sim import lerobot_format as fmt

DATA_FILE_MB = 100  # LeRobot's default data_files_size_in_mb (meta/info.json says the same)
# The columns a checksum covers: what the readers load (the index columns follow from the row).
DIGEST_COLUMNS = (*fmt.CAMERA_KEYS, fmt.STATE, fmt.ACTION, *fmt.TACTILE_KEYS)


def frames_digest(table: pa.Table) -> str:
    """sha256 of an episode's frames, by value (PNG bytes, float32 data): the same for the table
    written and the row group read back, whatever parquet stores besides."""
    h = hashlib.sha256()
    for name in DIGEST_COLUMNS:
        column = table[name].combine_chunks()
        h.update(name.encode())
        if pa.types.is_struct(column.type):  # an image: its encoded bytes
            for data in column.flatten()[0].to_pylist():
                h.update(data)
            continue
        while pa.types.is_fixed_size_list(column.type):
            column = column.flatten()
        h.update(np.ascontiguousarray(column.to_numpy(zero_copy_only=False), np.float32).tobytes())
    return h.hexdigest()


def row_groups(path: Path) -> list[pa.Table]:
    """The episodes (row groups) of a data file; [] when it is missing or unreadable."""
    try:
        pf = pq.ParquetFile(path)
        return [pf.read_row_group(g) for g in range(pf.num_row_groups)]
    except (OSError, pa.ArrowInvalid):
        return []


def write_groups(path: Path, groups: list[pa.Table]) -> None:
    """``path`` holding ``groups``, one row group each (none: the file is removed)."""
    if not groups:
        path.unlink(missing_ok=True)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with pq.ParquetWriter(tmp, groups[0].schema, compression="snappy") as writer:
        for group in groups:
            writer.write_table(group, row_group_size=max(1, group.num_rows))
    os.replace(tmp, path)


def append(path: Path, episode: pa.Table) -> None:
    write_groups(path, [*row_groups(path), episode])


def has_room(path: Path) -> bool:
    return path.exists() and path.stat().st_size < DATA_FILE_MB << 20


def next_file(chunk: int, file: int) -> tuple[int, int]:
    """The file after ``(chunk, file)``: LeRobot's numbering, ``CHUNK_SIZE`` files a chunk."""
    return (chunk, file + 1) if file + 1 < fmt.CHUNK_SIZE else (chunk + 1, 0)
