"""Back in a second: `tacforcing serve` with the shipped checkpoint reports SERVING soon after it
starts, and no model call stands between the start and the listeners."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc

TACFORCING = str(Path(sys.executable).with_name("tacforcing"))
# Generous for a shared CI machine: about 2 s on a quiet 2-core one (docs/serving.md).
COLD_START_LIMIT_S = 30.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serving(port: int) -> bool:
    with grpc.insecure_channel(f"127.0.0.1:{port}") as channel:
        try:
            reply = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=0.5)
        except grpc.RpcError:
            return False
    return reply.status == health_pb2.HealthCheckResponse.SERVING


def seconds_to_serving(extra: tuple[str, ...] = ()) -> float:
    """Start `tacforcing serve` (shipped checkpoint, free ports) and time it until health SERVING."""
    port = _free_port()
    cmd = [
        TACFORCING,
        "serve",
        "--grpc-port",
        str(port),
        "--zmq-port",
        str(_free_port()),
        "--metrics-port",
        "-1",
    ]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    start = time.perf_counter()
    proc = subprocess.Popen([*cmd, *extra], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not _serving(port):
            assert proc.poll() is None, f"serve exited with {proc.returncode}"
            assert time.perf_counter() - start < COLD_START_LIMIT_S, "not SERVING in time"
            time.sleep(0.02)
        return time.perf_counter() - start
    finally:
        proc.terminate()
        proc.wait(30)


def test_serve_is_serving_within_the_bound():
    seconds = seconds_to_serving()
    print(f"tacforcing serve: health SERVING after {seconds:.2f} s")
    assert seconds < COLD_START_LIMIT_S


def test_the_session_size_is_measured_after_the_listeners_serve(make_app, policy, monkeypatch):
    release, called = threading.Event(), threading.Event()
    real = policy.session_bytes

    def slow_session_bytes() -> int:
        called.set()
        release.wait(30)
        return real()

    monkeypatch.setattr(policy, "session_bytes", slow_session_bytes)
    app = make_app()  # returns while the model call is still held: it did not stand in the way
    assert called.wait(10) and app.store.session_bytes == 0
    release.set()
    deadline = time.monotonic() + 10
    while app.store.session_bytes == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert app.store.session_bytes == real() > 0
