"""collect --format lerobot and the npz export: LeRobotDataset v3.0 on disk, read back, resumed."""

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("pyarrow")
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from tacforcing.sim import SPEC  # noqa: E402
from tacforcing.sim.collect import collect  # noqa: E402
from tacforcing.sim.dataset import CorruptEpisodeError, open_dataset  # noqa: E402
from tacforcing.sim.lerobot_collect import collect_lerobot, export_npz  # noqa: E402
from tacforcing.sim.lerobot_format import checksum, is_lerobot_dataset  # noqa: E402
from tacforcing.sim.lerobot_reader import open_lerobot  # noqa: E402

SIZE, SEED, TASK = 16, 5, "insert_peg"  # the shortest expert episodes
ARRAYS = ("images", "proprio", "actions", "tactile")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    npz, lerobot = tmp_path_factory.mktemp("npz"), tmp_path_factory.mktemp("lerobot")
    collect([TASK], 2, str(npz), seed=SEED, image_size=SIZE, progress=False)
    collect_lerobot([TASK], 2, str(lerobot), seed=SEED, image_size=SIZE, progress=False)
    return npz, lerobot


def test_lerobot_collect_records_what_npz_collect_records(recorded):
    npz, lerobot = open_dataset(recorded[0]), open_lerobot(recorded[1])
    assert is_lerobot_dataset(recorded[1]) and not is_lerobot_dataset(recorded[0])
    assert [(e["task"], e["seed"]) for e in lerobot.episodes] == [
        (e["task"], e["seed"]) for e in npz.episodes
    ]
    for i, entry in enumerate(npz.episodes):
        a, b = npz.load(i), lerobot.load(i)
        for key in ARRAYS:  # PNG is lossless, floats are stored as float32: equal, not close
            assert b[key].dtype == a[key].dtype and np.array_equal(a[key], b[key]), key
        assert b["instruction"] == a["instruction"] and b["success"] == a["success"]
        got = lerobot.episodes[i]
        assert (got["length"], got["hidden"], got["failure"]) == (
            entry["length"],
            entry["hidden"],
            entry["failure"],
        )
    assert lerobot.verify() == []


def test_metadata_follows_the_v3_layout(recorded):
    root = recorded[1]
    info = json.loads((root / "meta/info.json").read_text())
    lengths = [e["length"] for e in open_lerobot(root).episodes]
    assert info["codebase_version"] == "v3.0" and info["fps"] == SPEC.control_hz
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, sum(lengths), 1)
    feats = info["features"]
    assert feats["observation.images.top"] == {
        "dtype": "image",
        "shape": [SIZE, SIZE, 3],
        "names": ["height", "width", "channels"],
    }
    assert feats["observation.state"]["shape"] == [SPEC.proprio_dim]
    assert feats["action"]["shape"] == [SPEC.action_dim]
    assert feats["observation.tactile.rh_index"]["shape"] == list(SPEC.tactile_shape[1:])
    # packed as LeRobot packs them: both episodes in one data file, one row group each
    assert pq.ParquetFile(root / "data/chunk-000/file-000.parquet").num_row_groups == 2
    assert not (root / "data/chunk-000/file-001.parquet").exists()
    assert len(pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")) == 2
    stats = json.loads((root / "meta/stats.json").read_text())
    demos = open_lerobot(root)
    # the reference in float64: float32 sums of a constant channel read a std of 1e-7, not 0
    actions = np.concatenate([demos.load_low_dim(i)["actions"] for i in range(len(demos))]).astype(np.float64)
    np.testing.assert_allclose(stats["action"]["mean"], actions.mean(0), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(stats["action"]["std"], actions.std(0), rtol=1e-5, atol=1e-7)
    assert stats["action"]["count"] == [len(actions)]
    assert np.array(stats["observation.images.top"]["mean"]).shape == (3, 1, 1)


def test_stats_carry_lerobots_quantiles(recorded):
    from tacforcing.sim.lerobot_format import read_episode_rows
    from tacforcing.sim.lerobot_stats import QUANTILES

    root = recorded[1]
    demos, rows = open_lerobot(root), read_episode_rows(root)
    per_episode = [demos.load_low_dim(i)["actions"] for i in range(len(demos))]
    counts = np.array([len(a) for a in per_episode], np.float64)
    stats = json.loads((root / "meta/stats.json").read_text())
    for name, q in QUANTILES.items():
        exact = [np.quantile(a.astype(np.float64), q, axis=0) for a in per_episode]
        for row, want in zip(rows, exact, strict=True):  # each episode's own: exact
            np.testing.assert_allclose(row[f"stats/action/{name}"], want, rtol=1e-6, atol=1e-9)
        pooled = sum(c * e for c, e in zip(counts, exact, strict=True)) / counts.sum()  # LeRobot's mean
        np.testing.assert_allclose(stats["action"][name], pooled, rtol=1e-6, atol=1e-9)
    top = stats["observation.images.top"]
    assert np.array(top["q01"]).shape == (3, 1, 1) and np.all(np.array(top["q01"]) <= np.array(top["q99"]))


def test_export_of_npz_demos_matches_collect(recorded, tmp_path):
    rows = export_npz(str(recorded[0]), str(tmp_path / "out"), progress=False)
    direct = open_lerobot(recorded[1]).episodes
    assert [checksum(r) for r in rows] == [e["sha256"] for e in direct]  # the same frames


def test_resume_keeps_whole_episodes_and_rewrites_a_damaged_one(recorded, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(recorded[1], out)
    first = open_lerobot(out).episodes
    path = out / first[1]["file"]
    path.write_bytes(path.read_bytes()[:100])  # an interrupted copy
    with pytest.raises(CorruptEpisodeError, match="checksum"):
        open_lerobot(out).load(1)
    again = collect_lerobot([TASK], 3, str(out), seed=SEED, image_size=SIZE, progress=False)
    assert [r["tacforcing/seed"] for r in again] == [SEED, SEED + 1, SEED + 2]
    assert [e["sha256"] for e in open_lerobot(out).episodes[:2]] == [
        e["sha256"] for e in first
    ]  # deterministic
    assert open_lerobot(out).verify() == []


def test_a_crash_after_the_data_before_its_table_is_cut_back(recorded, tmp_path):
    from tacforcing.sim import lerobot_files as files

    out = tmp_path / "ds"
    shutil.copytree(recorded[1], out)
    first = open_lerobot(out).episodes
    data, table = out / "data/chunk-000/file-000.parquet", out / "meta/episodes/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(table).slice(0, 1), table)  # the second episode's row never written
    assert len(files.row_groups(data)) == 2
    again = collect_lerobot([TASK], 2, str(out), seed=SEED, image_size=SIZE, progress=False)
    assert [r["tacforcing/seed"] for r in again] == [SEED, SEED + 1]
    assert len(files.row_groups(data)) == 2  # cut back to one, then the second recorded again
    assert [e["sha256"] for e in open_lerobot(out).episodes] == [e["sha256"] for e in first]
    assert open_lerobot(out).verify() == []


def test_an_altered_episode_in_a_packed_file_is_found_and_recorded_again(recorded, tmp_path):
    from tacforcing.sim import lerobot_files as files

    out = tmp_path / "ds"
    shutil.copytree(recorded[1], out)
    first = open_lerobot(out).episodes
    data = out / "data/chunk-000/file-000.parquet"
    groups = files.row_groups(data)
    actions = groups[1]["action"].to_pylist()
    actions[3] = [v + 0.5 for v in actions[3]]
    column = groups[1].schema.get_field_index("action")
    altered = groups[1].set_column(column, "action", pa.array(actions, groups[1].schema.field("action").type))
    files.write_groups(data, [groups[0], altered])
    demos = open_lerobot(out)
    demos.load(0)  # the other episode of the file is still sound
    with pytest.raises(CorruptEpisodeError, match="checksum mismatch in episode 1"):
        demos.load(1)
    collect_lerobot([TASK], 2, str(out), seed=SEED, image_size=SIZE, progress=False)
    assert [e["sha256"] for e in open_lerobot(out).episodes] == [e["sha256"] for e in first]


def test_a_full_data_file_is_followed_by_the_next(tmp_path, monkeypatch):
    from tacforcing.sim import lerobot_files as files

    monkeypatch.setattr(files, "DATA_FILE_MB", 0)  # every file is full after one episode
    collect_lerobot([TASK], 2, str(tmp_path / "ds"), seed=SEED, image_size=SIZE, progress=False)
    demos = open_lerobot(tmp_path / "ds")
    assert [e["file"] for e in demos.episodes] == [
        "data/chunk-000/file-000.parquet",
        "data/chunk-000/file-001.parquet",
    ]
    assert demos.verify() == [] and files.next_file(0, 999) == (1, 0)


def _as_one_episode_a_file(root) -> None:
    """The layout written before packing: episode e alone in file e, its row checksumming the file."""
    from tacforcing.sim import lerobot_files as files
    from tacforcing.sim.dataset import sha256
    from tacforcing.sim.lerobot_format import read_episode_rows

    packed, table = (
        root / "data/chunk-000/file-000.parquet",
        root / "meta/episodes/chunk-000/file-000.parquet",
    )
    groups, rows = files.row_groups(packed), read_episode_rows(root)
    for e, (group, row) in enumerate(zip(groups, rows, strict=True)):
        data = root / f"data/chunk-000/file-{e:03d}.parquet"
        pq.write_table(group, data)
        del row["tacforcing/frames_sha256"]
        row |= {"data/file_index": e, "meta/episodes/file_index": e, "tacforcing/sha256": sha256(data)}
        pq.write_table(pa.Table.from_pylist([row]), root / f"meta/episodes/chunk-000/file-{e:03d}.parquet")
    assert table.exists() and len(rows) == 2


def test_a_folder_of_one_episode_a_file_still_reads_and_resumes_packed(recorded, tmp_path):
    out = tmp_path / "old"
    shutil.copytree(recorded[1], out)
    _as_one_episode_a_file(out)
    old = open_lerobot(out)
    assert [e["packed"] for e in old.episodes] == [False, False] and old.verify() == []
    again = collect_lerobot([TASK], 3, str(out), seed=SEED, image_size=SIZE, progress=False)
    demos = open_lerobot(out)
    assert [r["tacforcing/seed"] for r in again] == [SEED, SEED + 1, SEED + 2]
    assert [e["file"] for e in demos.episodes][1:] == [
        "data/chunk-000/file-001.parquet",
        "data/chunk-000/file-002.parquet",
    ]
    assert [e["packed"] for e in demos.episodes] == [False, False, True] and demos.verify() == []


def test_other_camera_size_in_the_same_folder_is_refused(recorded):
    with pytest.raises(ValueError, match="other features"):
        collect_lerobot([TASK], 1, str(recorded[1]), seed=SEED, image_size=SIZE * 2, progress=False)


def test_lerobot_reads_it(recorded):
    """LeRobot's own reader, where the ``lerobot`` package installs (it does not beside torch 2.13 on
    Python 3.11: sim_robot/README.md)."""
    lerobot_dataset = pytest.importorskip("lerobot.datasets.lerobot_dataset")
    ds = lerobot_dataset.LeRobotDataset("tacforcing/demo", root=recorded[1])
    ours = open_lerobot(recorded[1])
    assert ds.num_episodes == 2 and len(ds) == sum(e["length"] for e in ours.episodes)
    ep = ours.load(1)
    item = ds[ours.episodes[0]["length"] + 3]  # frame 3 of episode 1
    assert item["task"] == ep["instruction"]
    np.testing.assert_array_equal(item["action"].numpy(), ep["actions"][3])
    np.testing.assert_array_equal(item["observation.tactile.lh_index"].numpy(), ep["tactile"][3, 1])
    top = (item["observation.images.top"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    np.testing.assert_array_equal(top, ep["images"][3, 0])
