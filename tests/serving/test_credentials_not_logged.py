"""No credential reaches a log line, at any level: a real ``serve`` at DEBUG with a token, driven
over gRPC, ZeroMQ and openpi's websocket with the right token and a wrong one, and a real ``run``
at DEBUG with the token; neither token's bytes may appear in anything either process wrote."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from websockets.sync.client import connect as ws_connect

from tacforcing.client.api import PolicyError
from tacforcing.client.connection import connect
from tacforcing.client.protocol.messages import StartChunk
from tacforcing.client.transports import Security
from tacforcing.server.model import fake_observation
from tacforcing.server.serving.random_init import sim_robot_config

TOKEN, WRONG = "tok-Zq81xW3vK0pR7s", "tok-wrongB4dd5e9Yy"
CLI = [sys.executable, "-m", "tacforcing.client.cli"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(server: subprocess.Popen, lines: list[str], text: str) -> None:
    end = time.monotonic() + 300
    while time.monotonic() < end:
        line = server.stderr.readline()
        assert line, "serve ended early:\n" + "".join(lines)
        lines.append(line)
        if text in line:
            return
    raise AssertionError(f"no {text!r}")


def _drive(transport: str, port: int, token: str) -> None:
    client = connect(f"127.0.0.1:{port}", transport, security=Security(token=token))
    try:
        client.server_info()
        obs, touch = fake_observation(sim_robot_config("tiny"), np.random.default_rng(0))
        client.transport.start_chunk(StartChunk("", 1, obs["images"], obs["proprio"], "", touch, 1), 30.0)
    except PolicyError as exc:
        assert token == WRONG, exc
    finally:
        client.close()


def _openpi(port: int, token: str) -> None:
    try:
        with ws_connect(
            f"ws://127.0.0.1:{port}", additional_headers={"Authorization": f"Api-Key {token}"}
        ) as ws:
            ws.recv(timeout=30)  # the metadata frame
    except Exception:  # the wrong key is refused at the handshake
        assert token == WRONG


@pytest.mark.parametrize("fmt", ["text", "json"])
def test_tokens_are_in_no_log_line_of_serve_or_run(fmt):
    ports = {name: _free_port() for name in ("grpc", "zmq", "openpi")}
    server = subprocess.Popen(
        [
            *CLI,
            *("serve", "--random-init", "--size", "tiny", "--token", TOKEN, "--log-level", "DEBUG"),
            *("--log-format", fmt, "--grpc-port", str(ports["grpc"]), "--zmq-port", str(ports["zmq"])),
            *("--openpi-port", str(ports["openpi"])),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    try:
        _wait_listening(server, lines, "openpi websocket listening")
        for token in (TOKEN, WRONG):
            _drive("grpc", ports["grpc"], token)
            _drive("zmq", ports["zmq"], token)
            _openpi(ports["openpi"], token)
        run = subprocess.run(
            [
                *(*CLI, "run", "--task", "lift_can", "--server", f"127.0.0.1:{ports['zmq']}"),
                *("--transport", "zmq", "--max-steps", "3", "--token", TOKEN, "--log-level", "DEBUG"),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr
    finally:
        server.terminate()
        out, err = server.communicate(timeout=60)
    served = "".join(lines) + err + out
    assert "DEBUG" in served and "websocket" in served  # the level the leak was seen at, and openpi ran
    dumps = [line for line in served.splitlines() if "websockets." in line and "DEBUG" in line]
    assert not dumps, dumps[:3]  # the library's request/frame dumps: most of a DEBUG log before
    for text in (served, run.stdout + run.stderr):
        for token in (TOKEN, WRONG):
            assert token not in text, [line for line in text.splitlines() if token in line][:3]


def test_the_mask_covers_arguments_and_tracebacks():
    import logging

    from tacforcing.client.redact import MASK, Redact

    mask = Redact([TOKEN, None, ""])
    record = logging.LogRecord("x", logging.ERROR, __file__, 1, "header %s", (f"Bearer {TOKEN}",), None)
    try:
        raise ValueError(f"bad token {TOKEN}")
    except ValueError:
        record.exc_info = sys.exc_info()
    assert mask.filter(record)
    assert record.getMessage() == f"header Bearer {MASK}"
    assert TOKEN not in record.exc_text and MASK in record.exc_text
