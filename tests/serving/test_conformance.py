"""One scenario over both transports: info -> start -> K-1 pushes -> end, equal to the offline reference."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.transports import TRANSPORTS
from tests.serving.conftest import connect
from tests.serving.helpers import episode_inputs, reference_chunk, stream_chunk


def _info_fields(client) -> dict:
    info = client.info()
    return {
        "version": info.protocol_version,
        "K": info.num_blocks,
        "B": info.block_size,
        "d_a": info.action_dim,
        "tactile": list(info.tactile_shape),
    }


def test_info_start_push_end_matches_reference(client, policy):
    cfg = policy.config
    info = _info_fields(client)
    assert info == {
        "version": "tacforcing.v1",
        "K": cfg.num_blocks,
        "B": cfg.block_size,
        "d_a": cfg.action_dim,
        "tactile": [cfg.num_fingertips, cfg.tactile_channels, *cfg.tactile_size],
    }
    obs, frames = episode_inputs(cfg, seed=11)
    blocks = stream_chunk(client, obs, frames, seed=1234)
    assert [b.block_index for b in blocks] == list(range(1, cfg.num_blocks + 1))
    assert [b.first_step for b in blocks] == [k * cfg.block_size for k in range(cfg.num_blocks)]
    assert [b.last_block for b in blocks] == [False] * (cfg.num_blocks - 1) + [True]
    assert {b.chunk_id for b in blocks} == {1} and {b.seed for b in blocks} == {1234}
    assert all(
        b.actions.shape == (cfg.block_size, cfg.action_dim) and b.actions.dtype == np.float32 for b in blocks
    )
    assert all(b.timing.total_us >= b.timing.compute_us > 0 and b.timing.batch_size >= 1 for b in blocks)
    streamed = np.concatenate([b.actions for b in blocks])
    np.testing.assert_allclose(streamed, reference_chunk(policy, obs, frames, 1234), atol=1e-5, rtol=1e-5)
    assert client.end(blocks[0].session_id) > 0
    with pytest.raises(PolicyError) as err:
        client.push(blocks[0].session_id, 99, 1, frames[0])
    assert err.value.code == "NOT_FOUND"


def test_second_chunk_on_live_session(client, policy):
    cfg = policy.config
    obs, frames = episode_inputs(cfg, seed=3)
    first = stream_chunk(client, obs, frames, seed=5)
    second = stream_chunk(
        client, obs, frames, seed=6, session_id=first[0].session_id, first_sequence=first[-1].sequence + 1
    )
    assert {b.chunk_id for b in second} == {2} and second[0].session_id == first[0].session_id
    np.testing.assert_allclose(
        np.concatenate([b.actions for b in second]),
        reference_chunk(policy, obs, frames, 6),
        atol=1e-5,
        rtol=1e-5,
    )


def test_retried_push_returns_the_same_block(client, policy):
    cfg = policy.config
    obs, frames = episode_inputs(cfg, seed=4)
    start = client.start(obs, frames[0], 1, seed=9)
    b2 = client.push(start.session_id, 2, 1, frames[1])
    again = client.push(start.session_id, 2, 1, frames[1])  # e.g. the reply was lost
    assert again.replayed and not b2.replayed and again.block_index == 2
    np.testing.assert_array_equal(again.actions, b2.actions)
    rest = [client.push(start.session_id, seq, 1, frames[seq - 1]) for seq in range(3, cfg.num_blocks + 1)]
    streamed = np.concatenate([start.actions, b2.actions] + [b.actions for b in rest])
    np.testing.assert_allclose(streamed, reference_chunk(policy, obs, frames, 9), atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_jpeg_camera_images_are_accepted(app, policy, transport):
    cv2 = pytest.importorskip("cv2")
    from tacforcing.client.protocol.tensors import Jpeg

    obs, frames = episode_inputs(policy.config, seed=8)
    images = {}
    for cam, image in obs["images"].items():
        ok, data = cv2.imencode(".jpg", np.ascontiguousarray(image[..., ::-1]))
        images[cam] = Jpeg(data.tobytes(), image.shape)
    client = connect(app, transport)
    assert "jpeg" in client.info().image_encodings
    block = client.start({**obs, "images": images}, frames[0], 1, seed=1)
    assert block.block_index == 1 and np.isfinite(block.actions).all()


@pytest.mark.parametrize("window", [None, 1, 2])
def test_block_replies_carry_the_schedule_of_the_unfinished_blocks(make_app, window):
    from tacforcing.server.model import random_policy, schedule, tiny_config
    from tacforcing.server.serving.app import ServingApp

    cfg = tiny_config(window=window)
    app = ServingApp(random_policy(cfg), make_app().opt)
    try:
        client = connect(app, "zmq")
        obs, frames = episode_inputs(cfg, seed=2)
        blocks = stream_chunk(client, obs, frames, seed=3)
        table = schedule.schedule_table(cfg).numpy()  # λ_k(n), n = 0 … N
        for b in blocks:  # after block k the server has run k·S steps
            expected = table[b.block_index * cfg.steps_per_block, b.block_index :]
            np.testing.assert_allclose(b.flow_times, expected, rtol=1e-6)
        assert blocks[-1].flow_times == ()
    finally:
        app.drain()
