"""collect -> open_dataset round trip, resume, and detection of a damaged episode."""

import json

import numpy as np
import pytest

from tacforcing.sim import SPEC
from tacforcing.sim.collect import collect
from tacforcing.sim.dataset import CorruptEpisodeError, open_dataset

SIZE = 16


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    collect(["lift_can"], 2, str(out), seed=5, image_size=SIZE, progress=False)
    return out


def test_round_trip(demos):
    ds = open_dataset(demos)
    assert len(ds) == 2
    assert [e["seed"] for e in ds.episodes] == [5, 6]
    ep = ds.load(0)
    t = ds.episodes[0]["length"]
    assert ep["images"].shape == (t, len(SPEC.cameras), SIZE, SIZE, 3) and ep["images"].dtype == np.uint8
    assert ep["proprio"].shape == (t, SPEC.proprio_dim)
    assert ep["actions"].shape == (t, SPEC.action_dim)
    assert ep["tactile"].shape == (t, *SPEC.tactile_shape)
    assert ep["success"] is True and ep["instruction"]
    assert ds.episodes[0]["hidden"]["fill_mass"] > 0
    assert ds.verify() == []


def test_resume_skips_finished_episodes(demos):
    before = json.loads((demos / "manifest.json").read_text())["episodes"]
    after = collect(["lift_can"], 3, str(demos), seed=5, image_size=SIZE, progress=False)["episodes"]
    assert after[:2] == before and len(after) == 3


def test_corrupt_episode_is_detected(demos, tmp_path):
    ds = open_dataset(demos)
    path = demos / ds.episodes[1]["file"]
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # a truncated file, as an interrupted copy leaves it
    with pytest.raises(CorruptEpisodeError, match="checksum"):
        ds.load(1)
    assert len(ds.verify()) == 1
    path.unlink()
    with pytest.raises(CorruptEpisodeError, match="missing"):
        ds.load(1)


def test_open_dataset_refuses_a_directory_without_manifest(tmp_path):
    with pytest.raises(FileNotFoundError):
        open_dataset(tmp_path)
