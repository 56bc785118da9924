"""``/metrics``: a server with metrics on, driven by the real robot client, scraped over HTTP."""

from __future__ import annotations

import json
import logging
import re
import urllib.request

import numpy as np
import pytest

pytest.importorskip("prometheus_client")

from tacforcing.client import connect  # noqa: E402
from tacforcing.client.protocol.errors import Code, PolicyError  # noqa: E402
from tacforcing.client.robots.base import Observation  # noqa: E402
from tacforcing.server.model import fake_observation  # noqa: E402
from tacforcing.server.serving.logs import JsonFormatter  # noqa: E402
from tacforcing.server.serving.options import MetricsOptions  # noqa: E402


def scrape(app) -> str:
    with urllib.request.urlopen(f"http://127.0.0.1:{app.metrics.port}/metrics", timeout=10) as reply:
        return reply.read().decode()


def sample(text: str, name: str, **labels: str) -> float:
    """The value of the sample ``name{labels}`` (0 when absent)."""
    for line in text.splitlines():
        m = re.fullmatch(r"([a-z_]+)(?:\{(.*)\})? (\S+)", line)
        if m is None or m.group(1) != name:
            continue
        have = dict(re.findall(r'(\w+)="([^"]*)"', m.group(2) or ""))
        if all(have.get(k) == v for k, v in labels.items()):
            return float(m.group(3))
    return 0.0


def drive(app, transport: str, pushes: int) -> None:
    config = app.core.config
    rng = np.random.default_rng(0)
    obs, tactile = fake_observation(config, rng)
    client = connect(app.address(transport), transport)
    try:
        client.start_chunk(Observation(obs["images"], obs["proprio"], obs["instruction"]), tactile)
        for _ in range(pushes):
            client.push_tactile(tactile)
    finally:
        client.close()


@pytest.mark.parametrize("transport", ["grpc", "zmq"])
def test_histograms_and_counters_grow_with_pushes(make_app, transport):
    app = make_app(metrics=MetricsOptions(port=0))
    pushes = app.core.config.num_blocks - 1
    assert pushes >= 1
    before = scrape(app)
    for name in ("tacforcing_block_seconds_count", "tacforcing_batch_size_count", "tacforcing_sessions_live"):
        assert name in before
    assert "tacforcing_build_info{" in before

    drive(app, transport, pushes)
    after = scrape(app)
    blocks = 1 + pushes
    assert sample(after, "tacforcing_blocks_total", transport=transport) == blocks
    assert sample(after, "tacforcing_chunks_total", transport=transport) == 1
    for stage in ("queue", "compute", "total"):
        grown = sample(after, "tacforcing_block_seconds_count", stage=stage)
        assert grown == sample(before, "tacforcing_block_seconds_count", stage=stage) + blocks
    assert sample(after, "tacforcing_batch_size_count") == blocks
    assert sample(after, "tacforcing_sessions_live") == 1
    assert sample(after, "tacforcing_model_calls_total") >= 1


def test_errors_are_counted_by_code_and_transport(make_app):
    app = make_app(metrics=MetricsOptions(port=0))
    client = connect(app.address("grpc"), "grpc")
    try:
        with pytest.raises(PolicyError) as err:
            client.transport.end_session("no-such-session", 5.0)
        assert err.value.code is Code.NOT_FOUND
    finally:
        client.close()
    text = scrape(app)
    assert sample(text, "tacforcing_errors_total", code="NOT_FOUND", transport="grpc") == 1


def test_no_metrics_endpoint_unless_asked(app):
    assert app.metrics is None


def test_json_log_lines_carry_the_session_fields():
    record = logging.LogRecord("tacforcing.serve", logging.INFO, __file__, 1, "block %d", (2,), None)
    record.session, record.chunk, record.block = "abc", 3, 2
    line = json.loads(JsonFormatter().format(record))
    assert line["msg"] == "block 2" and line["level"] == "INFO"
    assert (line["session"], line["chunk"], line["block"]) == ("abc", 3, 2)
    plain = logging.LogRecord("tacforcing.serve", logging.INFO, __file__, 1, "hello", (), None)
    assert "session" not in json.loads(JsonFormatter().format(plain))


def test_serve_flags_turn_metrics_on():
    from tacforcing.server.serving.options import ServeOptions
    from tacforcing.server.serving.serve_main import app_options

    assert app_options(ServeOptions()).metrics is None
    on = app_options(ServeOptions(host="0.0.0.0", metrics_port=9464)).metrics
    assert on == MetricsOptions("0.0.0.0", 9464)


def test_grafana_dashboard_queries_only_exported_metrics(make_app):
    from pathlib import Path

    dashboard = Path(__file__).parents[2] / "deploy" / "grafana" / "tacforcing-serving.json"
    queries = " ".join(t["expr"] for p in json.loads(dashboard.read_text())["panels"] for t in p["targets"])
    text = scrape(make_app(metrics=MetricsOptions(port=0)))
    exported = set(re.findall(r"^# TYPE ([a-z_]+) ", text, re.M))
    used = {re.sub(r"_(bucket|sum|count)$", "", m) for m in re.findall(r"tacforcing_[a-z_]+", queries)}
    assert used and used <= exported


def test_refusals_before_the_core_are_counted_too(make_app):
    """A header that names another session, bytes that are no message, a wrong token: each is an
    error a dashboard must show, though none of them reaches the session core."""
    import grpc
    import zmq

    from tacforcing.client.protocol import policy_pb2 as pb
    from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
    from tacforcing.client.protocol.routing import SESSION_HEADER

    app = make_app(metrics=MetricsOptions(port=0))
    channel = grpc.insecure_channel(app.address("grpc"))
    stub = pb_grpc.PolicyServiceStub(channel)
    with pytest.raises(grpc.RpcError):
        stub.EndSession(pb.EndSessionRequest(session_id="a"), metadata=((SESSION_HEADER, "b"),), timeout=10)
    channel.close()
    ctx = zmq.Context()
    try:
        sock = ctx.socket(zmq.DEALER)
        sock.connect(app.address("zmq"))
        sock.send(b"\xc1 not msgpack")
        assert sock.poll(10_000) and b"INVALID_ARGUMENT" in sock.recv_multipart()[-1]
        sock.close(linger=0)
    finally:
        ctx.destroy(linger=0)
    text = scrape(app)
    assert sample(text, "tacforcing_errors_total", code="INVALID_ARGUMENT", transport="grpc") == 1
    assert sample(text, "tacforcing_errors_total", code="INVALID_ARGUMENT", transport="zmq") == 1


def test_the_process_and_python_families_are_there(make_app):
    text = scrape(make_app(metrics=MetricsOptions(port=0)))
    assert sample(text, "process_resident_memory_bytes") > 0 and sample(text, "process_cpu_seconds_total") > 0
    assert "python_info{" in text and "python_gc_collections_total{" in text
