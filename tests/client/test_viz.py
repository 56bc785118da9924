"""A recorded Rerun session reads back with episodes told apart (task and seed in the entity paths,
events and tabs), each touch channel in its own view, holds and the block schedule in named views."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tacforcing.client import LoopOptions, connect, run_episode
from tacforcing.client.api import StartRequest
from tacforcing.client.viz import chunk_flow_times
from tacforcing.server.model import fake_observation
from tests.client.conftest import B, K, address, sim_config
from tests.client.rrd import blueprint_views, contents, printed, verify

ENTITIES = (
    "cameras/top",
    "cameras/left_wrist",
    "cameras/right_wrist",
    "tactile/lh_thumb/normal",
    "tactile/lh_thumb/shear",
    "tactile/rh_thumb/slip",
    "actions/executed",
    "actions/planned",
    "robot/held",
    "schedule/chunk/chunk_id",
    "schedule/blocks/block_index",
    "schedule/blocks/next_block",
    "schedule/flow_time",
    "latency/stall_ms",
    "latency/rtt_ms",
    "latency/server_ms",
    "events",
)
SEEDS = (3, 4)


def _views(root: str) -> set[tuple[str, str, str]]:
    """What a user should find in an episode's tab without arranging anything."""
    touch = {
        ("2D", f"{tip} {channel}", f"{root}/tactile/{tip}/{channel}")
        for tip in ("lh_thumb", "lh_index", "rh_thumb", "rh_index")
        for channel in ("normal", "shear", "slip")
    }
    return touch | {
        ("2D", "top", f"{root}/cameras/top"),
        ("TimeSeries", "held (1 = holding)", f"{root}/robot"),
        ("TimeSeries", "block schedule: block index", f"{root}/schedule/blocks"),
        ("TimeSeries", "block schedule: chunk", f"{root}/schedule/chunk"),
        ("TimeSeries", "block schedule: flow time per block", f"{root}/schedule/flow_time"),
        ("TextLog", "events", f"{root}/events"),
    }


def test_session_recording_tells_episodes_apart(app, sim_robot, tmp_path):
    from tacforcing.client.viz import SessionViz

    path = tmp_path / "session.rrd"
    viz = SessionViz(save=str(path), image_every=2)
    for seed in SEEDS:
        sim_robot.reset(seed=seed)
        stats = run_episode(
            sim_robot,
            connect(address(app, "zmq"), "zmq"),
            LoopOptions(max_steps=K * B + 2, seed=0),
            observer=viz.episode("lift_can", seed),
        )
        viz.end(stats.success, stats.failure)
        assert stats.blocks_received == K + 1
    viz.close()
    verify(path)
    entities, timelines = contents(path)
    for seed in SEEDS:
        expected = {f"/episodes/lift_can/seed_{seed}/{e}" for e in ENTITIES}
        assert entities >= expected, expected - entities
    assert "/events" in entities and {"step", "episode", "time"} <= timelines
    text = printed(path)
    views = blueprint_views(text)
    for seed in SEEDS:
        missing = _views(f"episodes/lift_can/seed_{seed}") - views
        assert not missing, missing
        assert f"[lift_can seed {seed}]" in text  # the episode's tab
        assert f"episode {SEEDS.index(seed)} (lift_can seed {seed}) started" in text
    assert ("TextLog", "session: episodes", "events") in views
    assert "[block 1, block 2, block 3, block 4]" in text  # the flow-time series have names


def test_the_same_seed_twice_keeps_both_episodes(app, sim_robot, tmp_path):
    from tacforcing.client.viz import SessionViz

    viz = SessionViz(save=str(tmp_path / "twice.rrd"))
    for _ in range(2):
        sim_robot.reset(seed=1)
        run_episode(
            sim_robot,
            connect(address(app, "zmq"), "zmq"),
            LoopOptions(max_steps=3, seed=0),
            observer=viz.episode("lift_can", 1),
        )
    viz.close()
    assert [e.root for e in viz.episodes] == ["episodes/lift_can/seed_1", "episodes/lift_can/seed_1_run1"]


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


def test_tiled_touch_puts_the_fingertips_side_by_side():
    from tacforcing.client.viz import log_touch_tiled

    class Recorder:
        def __init__(self):
            self.logged = {}

        def log(self, path, image):
            self.logged[path] = image

    class Rr:
        @staticmethod
        def DepthImage(image, meter, colormap):  # noqa: N802 - rerun's name
            return image

    touch = np.zeros((4, 5, 3, 2), np.float32)
    touch[2, 0] = 7.0  # the third pad presses
    touch[1, 3], touch[1, 4] = 3.0, 4.0  # the second slips at 5 (magnitude of x, y)
    rec = Recorder()
    log_touch_tiled(Rr, rec, "t", touch)
    assert set(rec.logged) == {"t/normal", "t/shear", "t/slip"}
    normal, slip = rec.logged["t/normal"], rec.logged["t/slip"]
    assert normal.shape == (3, 4 * 2 + 3)  # four 2-wide pads, one-taxel gaps
    assert (normal[:, 6:8] == 7).all() and normal.sum() == 7 * 6
    assert (slip[:, 3:5] == 5).all() and slip.sum() == 5 * 6
