"""A recorded Rerun session is read back and holds the expected entities and timelines."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tacforcing.client import LoopOptions, connect, run_episode
from tacforcing.client.viz import flow_times
from tests.client.conftest import B, K, address
from tests.client.rrd import contents, verify

EXPECTED = {
    "/cameras/top", "/cameras/left_wrist", "/cameras/right_wrist",
    "/tactile/lh_thumb/depth", "/tactile/rh_index/depth", "/tactile/rh_thumb/slip",
    "/actions/executed", "/actions/planned", "/robot/held",
    "/schedule/chunk_id", "/schedule/block_index", "/schedule/next_block", "/schedule/flow_time",
    "/latency/stall_ms", "/latency/rtt_ms", "/latency/server_ms", "/events",
}


def test_session_recording_reads_back(app, sim_robot, tmp_path):
    from tacforcing.client.viz import SessionViz

    path = tmp_path / "session.rrd"
    viz = SessionViz(save=str(path), image_every=2)
    for episode in range(2):
        sim_robot.reset(seed=episode)
        stats = run_episode(sim_robot, connect(address(app, "zmq"), "zmq"), LoopOptions(max_steps=K * B + 2, seed=0),
                            observer=viz)
        assert stats.blocks_received == K + 1
    viz.close()
    verify(path)
    entities, timelines = contents(path)
    assert entities >= EXPECTED, EXPECTED - entities
    assert {"step", "time"} <= timelines
    assert viz._last_step == 2 * (K * B + 2) - 1  # one step timeline across both episodes


def test_flow_times_follow_the_paper_schedule(app):
    info = connect(address(app, "grpc"), "grpc").server_info()
    np.testing.assert_allclose(flow_times(info, 2), [1.0, 1.0, 2 / 3, 0.5])


def test_flow_times_follow_the_reported_window(app):
    info = connect(address(app, "zmq"), "zmq").server_info()
    assert info.schedule_window == info.num_blocks  # the served model uses the paper schedule
    windowed = replace(info, schedule_window=1)
    np.testing.assert_allclose(flow_times(windowed, 2), [1.0, 1.0, 0.0, 0.0])
