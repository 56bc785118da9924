"""The openpi websocket listener, driven with openpi's framing from our own environment (fast).

The real ``openpi-client`` package (numpy < 2, its own environment) drives a full simulated episode
in ``tests/serving/test_openpi_client.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from websockets.sync.client import connect

from tacforcing.client.protocol import openpi_numpy
from tacforcing.client.protocol.msgpack_ndarray import CodecError
from tacforcing.server.serving.options import OpenpiOptions
from tests.serving.helpers import episode_inputs, reference_chunk


@pytest.fixture
def openpi_app(make_app):
    return make_app(openpi=OpenpiOptions(port=0))


def _obs(app, tactile_only: bool = False, frame: int = 0, **extra) -> dict:
    obs, frames = episode_inputs(app.core.config, seed=0)
    if tactile_only:
        return {"observation/tactile": frames[frame], **extra}
    images = {f"observation/images/{cam}": img for cam, img in obs["images"].items()}
    return {
        **images,
        "observation/state": obs["proprio"],
        "observation/tactile": frames[frame],
        "prompt": obs["instruction"],
        **extra,
    }


def _infer(ws, obs: dict):
    ws.send(openpi_numpy.packb(obs))
    reply = ws.recv()
    return reply if isinstance(reply, str) else openpi_numpy.unpackb(reply)


def test_codec_round_trips_openpi_arrays_and_refuses_objects():
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    out = openpi_numpy.unpackb(openpi_numpy.packb({"a": a, "s": np.float64(2.5), "p": "x"}))
    assert np.array_equal(out["a"], a) and out["a"].dtype == np.float32 and out["p"] == "x"
    with pytest.raises(CodecError):
        openpi_numpy.packb({"o": np.array([object()], dtype=object)})
    forged = {b"__ndarray__": True, b"data": b"\x00" * 8, b"dtype": "|O", b"shape": [1]}
    with pytest.raises(CodecError, match="not allowed"):
        openpi_numpy.unpackb(openpi_numpy.packb(forged))
    short = {b"__ndarray__": True, b"data": b"\x00" * 7, b"dtype": "<f4", b"shape": [2]}
    with pytest.raises(CodecError, match="does not match"):
        openpi_numpy.unpackb(openpi_numpy.packb(short))


def test_metadata_frame_is_the_server_info(openpi_app):
    with connect(openpi_app.address("openpi"), compression=None) as ws:
        meta = openpi_numpy.unpackb(ws.recv())
    cfg = openpi_app.core.config
    assert meta["protocol_version"] == "tacforcing.v1"
    assert (meta["num_blocks"], meta["block_size"], meta["action_dim"]) == (
        cfg.num_blocks,
        cfg.block_size,
        cfg.action_dim,
    )
    assert {"cameras", "proprio", "tactile", "limits", "image_encodings"} <= set(meta)


def test_infer_starts_a_chunk_then_pushes_touch_block_by_block(openpi_app):
    cfg = openpi_app.core.config
    with connect(openpi_app.address("openpi"), compression=None) as ws:
        ws.recv()
        first = _infer(ws, _obs(openpi_app, seed=7))
        assert first["actions"].shape == (cfg.block_size, cfg.action_dim)
        assert (first["chunk_id"], first["block_index"], first["seed"]) == (1, 1, 7)
        blocks = [_infer(ws, _obs(openpi_app, True, k)) for k in range(1, cfg.num_blocks)]
        assert [b["block_index"] for b in blocks] == list(range(2, cfg.num_blocks + 1))
        obs, frames = episode_inputs(cfg, seed=0)  # the blocks are the model's own chunk, touch included
        streamed = np.concatenate([b["actions"] for b in [first, *blocks]])
        np.testing.assert_allclose(
            streamed, reference_chunk(openpi_app.core.policy, obs, frames, 7), atol=1e-4
        )
        assert blocks[-1]["last_block"] and len({b["session_id"] for b in [first, *blocks]}) == 1
        again = _infer(ws, _obs(openpi_app))  # after the last block: a new chunk on the same session
        assert (again["chunk_id"], again["block_index"]) == (2, 1)
        assert again["session_id"] == first["session_id"]
        assert len(openpi_app.store) == 1
    openpi_app.listeners["openpi"].stop(1.0)  # closing the connection ended the session
    assert len(openpi_app.store) == 0


def test_same_seed_same_blocks_and_nested_observations_work(openpi_app):
    def chunk(obs):
        with connect(openpi_app.address("openpi"), compression=None) as ws:
            ws.recv()
            return _infer(ws, obs)["actions"]

    flat = _obs(openpi_app, seed=3)
    nested = {
        "observation": {
            "images": {k.rsplit("/", 1)[1]: v for k, v in flat.items() if "/images/" in k},
            "state": flat["observation/state"].astype(np.float64),  # numpy's default float: cast
            "tactile": flat["observation/tactile"],
        },
        "prompt": flat["prompt"],
        "seed": 3,
    }
    assert np.array_equal(chunk(flat), chunk(nested))


def test_a_refused_request_is_one_text_line_and_the_session_goes_on(openpi_app):
    with connect(openpi_app.address("openpi"), compression=None) as ws:
        ws.recv()
        bad = _obs(openpi_app)
        bad["observation/state"] = np.zeros(3, np.float32)
        reply = _infer(ws, bad)
        assert isinstance(reply, str) and reply.startswith("INVALID_ARGUMENT: proprio")
        assert "\n" not in reply
        assert _infer(ws, _obs(openpi_app))["block_index"] == 1  # the connection stayed usable


def test_api_key_is_required_when_the_server_has_a_token(make_app):
    app = make_app(token="s3cret", openpi=OpenpiOptions(port=0, token="s3cret"))  # every listener keyed
    with pytest.raises(Exception, match="401"):
        connect(app.address("openpi"))
    with connect(app.address("openpi"), additional_headers={"Authorization": "Api-Key s3cret"}) as ws:
        assert openpi_numpy.unpackb(ws.recv())["protocol_version"] == "tacforcing.v1"


def test_an_open_openpi_port_beside_keyed_transports_is_refused(make_app):
    with pytest.raises(ValueError, match="openpi would accept anyone"):
        make_app(token="s3cret", openpi=OpenpiOptions(port=0))


@pytest.mark.parametrize(
    ("change", "said"),
    [
        ({"prompt": None}, "prompt: required to start a chunk"),
        ({"prompt": None, "promt": "lift"}, "unknown key 'promt': did you mean 'prompt'?"),
        ({"observation/gripper": np.zeros(2, np.float32)}, "unknown key 'observation/gripper'"),
    ],
)
def test_a_missing_or_misspelt_prompt_or_an_unknown_key_is_refused(openpi_app, change, said):
    obs = {k: v for k, v in {**_obs(openpi_app), **change}.items() if v is not None}
    with connect(openpi_app.address("openpi"), compression=None) as ws:
        ws.recv()
        reply = _infer(ws, obs)
        assert isinstance(reply, str) and reply.startswith("INVALID_ARGUMENT: ") and said in reply


def test_every_refusal_is_counted_and_logged_with_its_reason(make_app, caplog):
    import logging

    from tacforcing.server.serving.options import MetricsOptions
    from tests.serving.test_metrics import sample, scrape

    app = make_app(openpi=OpenpiOptions(port=0), metrics=MetricsOptions(port=0))
    wrong_state = {**_obs(app), "observation/state": np.zeros(3, np.float32)}  # refused by the core
    frames = [b"\xc1", "text", openpi_numpy.packb({**_obs(app), "x": 1}), openpi_numpy.packb(wrong_state)]
    with caplog.at_level(logging.INFO), connect(app.address("openpi"), compression=None) as ws:
        ws.recv()
        for frame in frames:
            ws.send(frame)
            assert ws.recv().startswith("INVALID_ARGUMENT: ")
    counted = sample(scrape(app), "tacforcing_errors_total", code="INVALID_ARGUMENT", transport="openpi")
    assert counted == len(frames)
    refusals = [r.getMessage() for r in caplog.records if "openpi request refused" in r.getMessage()]
    assert len(refusals) == len(frames) and "unknown key 'x'" in refusals[2] and "proprio" in refusals[3]
