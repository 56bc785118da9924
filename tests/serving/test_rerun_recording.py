"""The server's Rerun recording (``serve --rerun-save``): one subtree per session that ran, a file that
verifies, and a recorder that drops events rather than delay a block when it falls behind."""

from __future__ import annotations

import threading
import urllib.request

import numpy as np
import pytest

pytest.importorskip("rerun")

from tacforcing.client import connect  # noqa: E402
from tacforcing.client.policy_client import ClientOptions  # noqa: E402
from tacforcing.client.protocol.errors import Code, PolicyError  # noqa: E402
from tacforcing.client.robots.base import Observation  # noqa: E402
from tacforcing.server.model import fake_observation  # noqa: E402
from tacforcing.server.serving.options import MetricsOptions, RerunOptions, ServeOptions  # noqa: E402
from tacforcing.server.serving.serve_main import app_options  # noqa: E402
from tests.client.rrd import blueprint_views, contents, printed, verify  # noqa: E402
from tests.serving.helpers import Wire  # noqa: E402
from tests.serving.test_metrics import sample  # noqa: E402

PER_BLOCK = ("actions", "schedule/block_index", "schedule/chunk_id", "timing/total_ms", "timing/queue_ms")


def run_session(app, transport: str, chunks: int = 1) -> str:
    """A robot over ``transport`` through the real client: ``chunks`` full chunks; its session id."""
    config = app.core.config
    obs, tactile = fake_observation(config, np.random.default_rng(0))
    client = connect(app.address(transport), transport, options=ClientOptions(timeout_s=30.0))
    try:
        for _ in range(chunks):
            block = client.start_chunk(
                Observation(obs["images"], obs["proprio"], obs["instruction"]), tactile
            )
            for _ in range(config.num_blocks - 1):
                block = client.push_tactile(tactile)
        return block.session_id
    finally:
        client.close()


def session_roots(entities: set[str]) -> set[str]:
    return {e.split("/")[2] for e in entities if e.startswith("/sessions/")}


def test_two_sessions_record_one_subtree_each(make_app, tmp_path):
    path = tmp_path / "fleet.rrd"
    app = make_app(rerun=RerunOptions(save=path))
    ran = {run_session(app, "grpc"), run_session(app, "zmq", chunks=2)}
    wire = Wire("zmq", app.address("zmq"))
    try:
        with pytest.raises(PolicyError) as refused:  # a refusal of a session nobody opened
            wire.push("0" * 32, 1, 1, fake_observation(app.core.config, np.random.default_rng(1))[1])
    finally:
        wire.close()
    assert refused.value.code == Code.NOT_FOUND
    app.drain()

    verify(path)
    entities, timelines = contents(path)
    assert session_roots(entities) == ran
    for sid in ran:
        missing = [p for p in PER_BLOCK if f"/sessions/{sid}/{p}" not in entities]
        assert not missing
        # touch: one image per channel with every fingertip side by side (3 logs a reading, not 3·M)
        tiled = {e for e in entities if e.startswith(f"/sessions/{sid}/tactile/")}
        assert tiled == {f"/sessions/{sid}/tactile/{c}" for c in ("normal", "shear", "slip")}
    if app.core.config.num_blocks > 1:
        assert all(f"/sessions/{sid}/schedule/flow_time" in entities for sid in ran)
    assert "/server/events" in entities  # the unknown session's refusal, outside every subtree
    assert {"time", "step"} <= timelines
    views = blueprint_views(printed(path))
    assert ("TextLog", "events, every session", "/") in views
    for sid in ran:
        assert ("TextLog", "events", f"sessions/{sid}/events") in views
    assert app.rerun is not None and app.rerun.dropped == 0


class Stalled:
    """A writer stuck in its first Rerun call (a viewer that stopped reading) until released."""

    def __init__(self) -> None:
        self.release, self.entered, self.events = threading.Event(), threading.Event(), 0

    def write(self, event: object) -> None:
        self.events += 1
        self.entered.set()
        self.release.wait(120)

    def close(self) -> None:
        pass


def test_a_stalled_recorder_drops_events_and_never_delays_a_block(make_app, tmp_path):
    queue_size = 2
    app = make_app(
        metrics=MetricsOptions(port=0), rerun=RerunOptions(save=tmp_path / "r.rrd", queue_size=queue_size)
    )
    real, stalled = app.rerun.writer, Stalled()
    app.rerun.writer = stalled
    try:
        blocks = 0
        for transport in ("grpc", "zmq", "grpc"):  # every request answered while the writer is stuck
            run_session(app, transport)
            blocks += app.core.config.num_blocks
        assert stalled.entered.wait(60) and stalled.events == 1
        rec = app.rerun
        assert rec.dropped > 0 and rec.dropped + rec.queue.qsize() + stalled.events == blocks
        with urllib.request.urlopen(f"http://127.0.0.1:{app.metrics.port}/metrics", timeout=10) as r:
            assert sample(r.read().decode(), "tacforcing_rerun_dropped_total") == rec.dropped
    finally:
        stalled.release.set()
        real.close()


def test_serve_flags_turn_the_recording_on(tmp_path):
    assert app_options(ServeOptions()).rerun is None
    on = app_options(
        ServeOptions(rerun_save=tmp_path / "a.rrd", rerun_connect="rerun+http://127.0.0.1:1/proxy")
    )
    assert on.rerun == RerunOptions(save=tmp_path / "a.rrd", connect="rerun+http://127.0.0.1:1/proxy")
