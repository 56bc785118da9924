"""One full simulated episode through openpi's own client against a real ``tacforcing serve``.

openpi-client (PyPI) needs numpy < 2, so it cannot live in our environment: the test makes its own
virtual environment once, in a cache folder reused between runs ($TACFORCING_OPENPI_VENV, default
~/.cache/tacforcing/openpi-client-venv), and runs ``tests/serving/openpi/driver.py`` there: an
unmodified ``WebsocketClientPolicy`` + ``ActionChunkBroker``. The simulator runs here and hands it
one observation per control step over a pipe. Skipped only when pip cannot reach the registry.
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from tacforcing.client.protocol import openpi_numpy

DRIVER = Path(__file__).parent / "openpi" / "driver.py"
VENV = Path(os.environ.get("TACFORCING_OPENPI_VENV", Path.home() / ".cache/tacforcing/openpi-client-venv"))
TASK, SEED, IMAGE_SIZE = "lift_can", 5, 32  # the shipped checkpoint's camera size
# openpi-client 0.1.2 imports typing_extensions without declaring it: name it too.
PACKAGES = ("openpi-client", "typing-extensions")
PROBE = "from openpi_client import action_chunk_broker, websocket_client_policy"
NO_REGISTRY = ("Could not find a version", "No matching distribution", "Network is unreachable", "connection")


def openpi_python() -> Path:
    """The cached environment's python, made (venv + pip install openpi-client) when missing."""
    python = VENV / "bin" / "python"
    if python.exists() and subprocess.run([python, "-c", PROBE]).returncode == 0:
        return python
    subprocess.run([sys.executable, "-m", "venv", "--clear", VENV], check=True)
    pip = subprocess.run(
        [python, "-m", "pip", "install", "-q", *PACKAGES], capture_output=True, text=True, timeout=600
    )
    if pip.returncode != 0:
        if any(s.lower() in pip.stderr.lower() for s in NO_REGISTRY):
            pytest.skip(f"pip cannot install openpi-client here (no registry?): {pip.stderr.strip()[-300:]}")
        raise RuntimeError(f"pip install openpi-client failed:\n{pip.stderr}")
    return python


class Server:
    """``tacforcing serve`` with only the openpi listener, on a free loopback port."""

    def __init__(self) -> None:
        cmd = [sys.executable, "-m", "tacforcing.client.cli", "serve", "--host", "127.0.0.1"]
        cmd += ["--grpc-port", "-1", "--zmq-port", "-1", "--openpi-port", "0", "--torch-threads", "1"]
        self.proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        found = threading.Event()
        self.port = 0

        def read() -> None:
            assert self.proc.stderr is not None
            for line in self.proc.stderr:
                self.lines.append(line)
                if m := re.search(r"openpi websocket listening on ws://127\.0\.0\.1:(\d+)", line):
                    self.port = int(m.group(1))
                    found.set()

        threading.Thread(target=read, daemon=True).start()
        if not found.wait(120):
            self.stop()
            raise RuntimeError("serve did not start:\n" + "".join(self.lines))

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(30)


class Driver:
    """The openpi client process: one frame out (an observation), one frame back (the step's action)."""

    def __init__(self, python: Path, port: int) -> None:
        self.proc = subprocess.Popen(
            [python, DRIVER, "127.0.0.1", str(port)], stdin=subprocess.PIPE, stdout=subprocess.PIPE
        )
        self.metadata = self._read()

    def _read(self) -> dict:
        assert self.proc.stdout is not None
        head = self.proc.stdout.read(4)
        assert len(head) == 4, "the openpi driver died"
        return openpi_numpy.unpackb(self.proc.stdout.read(struct.unpack(">I", head)[0]))

    def infer(self, obs: dict) -> dict:
        assert self.proc.stdin is not None
        data = openpi_numpy.packb(obs)
        self.proc.stdin.write(struct.pack(">I", len(data)) + data)
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> int:
        self.infer_close()
        return self.proc.wait(30)

    def infer_close(self) -> None:
        data = openpi_numpy.packb({"close": True})
        assert self.proc.stdin is not None
        self.proc.stdin.write(struct.pack(">I", len(data)) + data)
        self.proc.stdin.close()


def openpi_observation(robot) -> dict:
    """Our robot's observation in the documented openpi layout (server/README.md)."""
    seen = robot.observe()
    obs = {f"observation/images/{cam}": img for cam, img in seen.images.items()}
    obs["observation/state"] = seen.proprio
    obs["observation/tactile"] = robot.read_tactile()
    obs["prompt"] = seen.instruction
    return obs


def test_openpi_client_drives_a_full_simulated_episode():
    from tacforcing.sim.robot import SimRobot

    python = openpi_python()
    server = Server()
    robot = driver = None
    try:
        robot = SimRobot(TASK, image_size=IMAGE_SIZE)
        driver = Driver(python, server.port)
        meta = driver.metadata
        assert meta["protocol_version"] == "tacforcing.v1" and meta["action_dim"] == robot.spec.action_dim
        robot.reset(seed=SEED)
        steps = []
        while not robot.status().done:
            result = driver.infer(openpi_observation(robot))
            action = np.asarray(result["actions"])
            assert action.shape == (robot.spec.action_dim,) and np.isfinite(action).all()
            steps.append((result["chunk_id"], result["block_index"]))
            robot.apply(action)
        assert driver.close() == 0
        status = robot.status()
    finally:
        if driver is not None and driver.proc.poll() is None:
            driver.proc.kill()
        if robot is not None:
            robot.close()
        server.stop()
    B, K = meta["block_size"], meta["num_blocks"]
    # The broker asked for a new block every B steps; the server streamed blocks 1..K, then a new chunk.
    blocks = steps[::B]
    assert all(s == blocks[i // B] for i, s in enumerate(steps))
    expected = [(1 + i // K, 1 + i % K) for i in range(len(blocks))]
    assert blocks == expected and len(blocks) > K  # this episode runs past its first chunk
    assert status.done
