"""The fingertip sensor reproduces its golden file: the maps recorded from real expert episodes
(tests/golden/make_tactile_golden.py), read again from the same raw contacts and solver forces, and the
noise drawn from the same seed. Any change to the readout's numbers shows here."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tacforcing.sim.tactile import PadSensor, _Period, add_noise

GOLDEN = Path(__file__).parents[1] / "golden" / "tactile_readout.npz"
EPISODES = ("lift_can", "wipe_board")
_DATA = ("cvel", "subtree_com", "geom_xpos", "geom_xmat")


def _model(golden: np.lib.npyio.NpzFile, name: str) -> SimpleNamespace:
    fields = {k: golden[f"{name}/model/{k}"] for k in ("geom_bodyid", "body_rootid", "geom_size")}
    return SimpleNamespace(ngeom=int(golden[f"{name}/model/ngeom"]), **fields)


def _samples(golden: np.lib.npyio.NpzFile, name: str) -> list[SimpleNamespace]:
    """Each recorded physics step as the parts of an MjData the sensor reads."""
    ends = np.cumsum(golden[f"{name}/ncon"])
    starts = ends - golden[f"{name}/ncon"]
    out = []
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        contact = SimpleNamespace(**{k: golden[f"{name}/{k}"][a:b] for k in ("geom", "pos", "frame")})
        contact.efc_address = golden[f"{name}/efc_address"][a:b]
        fields = {k: golden[f"{name}/{k}"][i] for k in _DATA}
        efc = golden[f"{name}/efc_force"][3 * a : 3 * b]
        out.append(SimpleNamespace(ncon=b - a, contact=contact, efc_force=efc, **fields))
    return out


def _replay(golden: np.lib.npyio.NpzFile, name: str, room: int | None = None) -> np.ndarray:
    sensor = PadSensor(_model(golden, name), list(golden[f"{name}/model/pads"]))
    if room is not None:  # start the period's arrays this small: they must grow without loss
        model = sensor.model
        sensor._period = _Period(len(model.body_rootid), model.ngeom, samples=room, contacts=room)
    samples = iter(_samples(golden, name))
    maps = []
    for count in golden[f"{name}/per_period"]:
        sensor.begin_period()
        for _ in range(count):
            sensor.sample(next(samples))
        maps.append(sensor.end_period().copy())
    return np.stack(maps)


@pytest.mark.parametrize("name", EPISODES)
@pytest.mark.parametrize("room", [None, 1])
def test_the_readout_matches_the_recorded_maps(name: str, room: int | None) -> None:
    golden = np.load(GOLDEN)
    expected = golden[f"{name}/maps"]
    assert expected[:, :, 0].sum(axis=(2, 3)).max() > 0.5  # the recorded periods do touch something (N)
    np.testing.assert_allclose(_replay(golden, name, room), expected, rtol=1e-4, atol=1e-6)


def test_the_noise_stream_is_the_recorded_one() -> None:
    golden = np.load(GOLDEN)
    maps = golden["noise/clean"].copy()
    add_noise(maps, np.random.default_rng(int(golden["noise/seed"])))
    np.testing.assert_array_equal(maps, golden["noise/noisy"])
