"""A recorded Rerun session is read back and holds the expected entities and timelines."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tacforcing.client import LoopOptions, connect, run_episode
from tacforcing.client.api import StartRequest
from tacforcing.client.viz import chunk_flow_times
from tacforcing.server.model import fake_observation
from tests.client.conftest import B, K, address, sim_config
from tests.client.rrd import contents, verify

EXPECTED = {
    "/cameras/top",
    "/cameras/left_wrist",
    "/cameras/right_wrist",
    "/tactile/lh_thumb/normal",
    "/tactile/rh_index/normal",
    "/tactile/rh_thumb/slip",
    "/actions/executed",
    "/actions/planned",
    "/robot/held",
    "/schedule/chunk_id",
    "/schedule/block_index",
    "/schedule/next_block",
    "/schedule/flow_time",
    "/latency/stall_ms",
    "/latency/rtt_ms",
    "/latency/server_ms",
    "/events",
}


def test_session_recording_reads_back(app, sim_robot, tmp_path):
    from tacforcing.client.viz import SessionViz

    path = tmp_path / "session.rrd"
    viz = SessionViz(save=str(path), image_every=2)
    for episode in range(2):
        sim_robot.reset(seed=episode)
        stats = run_episode(
            sim_robot,
            connect(address(app, "zmq"), "zmq"),
            LoopOptions(max_steps=K * B + 2, seed=0),
            observer=viz,
        )
        assert stats.blocks_received == K + 1
    viz.close()
    verify(path)
    entities, timelines = contents(path)
    assert entities >= EXPECTED, EXPECTED - entities
    assert {"step", "time"} <= timelines
    assert viz._last_step == 2 * (K * B + 2) - 1  # one step timeline across both episodes


def test_flow_times_come_from_the_server(app):
    client = connect(address(app, "grpc"), "grpc")
    info = client.server_info()
    obs, tactile = fake_observation(sim_config(), np.random.default_rng(0))
    first = client.transport.start_chunk(
        StartRequest("", 1, obs["images"], obs["proprio"], "x", tactile, 0), 5.0
    )
    second = client.transport.push_tactile(first.session_id, 2, first.chunk_id, tactile, 5.0)
    np.testing.assert_allclose(chunk_flow_times(second, info.num_blocks), [1.0, 1.0, 2 / 3, 0.5], rtol=1e-6)
    assert chunk_flow_times(replace(second, flow_times=()), info.num_blocks) is None  # an older server
