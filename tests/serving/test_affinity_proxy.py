"""Two real replicas behind a real nginx (the shipped config): every call of a session reaches the
replica that holds it, and when a replica is stopped — drained, or a server process killed with
SIGKILL — its robots open fresh sessions on the live one and keep moving, while the other replica's
robots notice nothing."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Block
from tacforcing.client.robots.base import Observation
from tacforcing.server.model import save_checkpoint
from tacforcing.server.serving.observe import Observers
from tests.serving.helpers import episode_inputs
from tests.serving.nginx_proxy import INSTALL_HINT, NginxProxy, nginx_binary

NAMES = ("replica-a", "replica-b")
OPTIONS = ClientOptions(timeout_s=5.0, budget_s=10.0)  # generous: a loaded 2-core machine


class Served:
    """Counts the blocks a replica served per session, and the refusals it gave."""

    def __init__(self) -> None:
        self.blocks: Counter[str] = Counter()
        self.refused: list[Code] = []

    def replied(self, transport, request, reply) -> None:
        if isinstance(reply, Block):
            self.blocks[reply.session_id] += 1

    def failed(self, transport, request, code) -> None:
        self.refused.append(code)


class Robot:
    """One robot's PolicyClient through the proxy, with its own inputs."""

    def __init__(self, address: str, policy, seed: int) -> None:
        self.client = PolicyClient(lambda: GrpcTransport(address), OPTIONS)
        obs, self.frames = episode_inputs(policy.config, seed)
        self.obs = Observation(obs["images"], obs["proprio"], obs["instruction"])
        self.requests: Counter[str] = Counter()  # blocks received per session id

    def start(self) -> Block:
        block = self.client.start_chunk(self.obs, self.frames[0])
        self.requests[block.session_id] += 1
        return block

    def push(self) -> Block:
        k = self.client.last.block_index
        block = self.client.push_tactile(self.frames[k % len(self.frames)])
        self.requests[block.session_id] += 1
        return block

    def finish_chunk(self) -> None:
        while not self.client.last.last_block:
            self.push()


@pytest.fixture
def nginx():
    binary = nginx_binary()
    if binary is None:
        pytest.skip(INSTALL_HINT)
    return binary


def _holders(apps: dict, session_id: str) -> list[str]:
    return [name for name, app in apps.items() if app.store.lookup(session_id) is not None]


def _recover(robot: Robot, within_s: float = 20.0) -> Block:
    """What the control loop does after a fault: reconnect when the link broke, start a fresh chunk."""
    ends = time.monotonic() + within_s
    while True:
        try:
            return robot.start()
        except PolicyError as exc:
            if time.monotonic() > ends:
                raise
            if exc.code is not Code.NOT_FOUND:
                robot.client.reconnect()


def test_sessions_stick_to_their_replica_and_survive_losing_one(make_app, policy, nginx, tmp_path):
    apps = {name: make_app(zmq=None, replica_id=name, grace_s=0.0) for name in NAMES}
    served = {name: Served() for name in NAMES}
    for name, app in apps.items():
        app.core.observer = Observers(served[name], app.core.observer)
    with NginxProxy(nginx, tmp_path, [apps[n].address("grpc") for n in NAMES]) as proxy:
        robots: list[Robot] = []
        try:
            _run(apps, served, proxy, policy, robots)
        finally:
            for robot in robots:
                robot.client.close()


def _run(apps, served, proxy, policy, robots: list[Robot]) -> None:
    # Calls without a session (GetServerInfo) have no key: nginx spreads them over both replicas.
    probe = GrpcTransport(proxy.address)
    try:
        assert {probe.server_info(5.0).replica_id for _ in range(8)} == set(NAMES)
    finally:
        probe.close()

    # Open sessions until each replica holds at least two (the ids are random: the hash spreads them).
    home: dict[int, str] = {}
    while min(Counter(home.values()).get(n, 0) for n in NAMES) < 2:
        assert len(robots) < 24, f"24 sessions and still not two per replica: {Counter(home.values())}"
        robot = Robot(proxy.address, policy, seed=len(robots))
        robots.append(robot)
        opened = robot.start()
        (home[id(robot)],) = _holders(apps, opened.session_id)

    # Whole chunks, a second one begun: every block of a session came from the one replica holding it.
    for robot in robots:
        robot.finish_chunk()
        robot.start()
        robot.push()
    for robot in robots:
        (sid,) = robot.requests
        assert _holders(apps, sid) == [home[id(robot)]]
        assert served[home[id(robot)]].blocks[sid] == robot.requests[sid]
    assert served["replica-a"].refused == served["replica-b"].refused == []

    # Lose a replica mid-chunk: its robots get NOT_FOUND or UNAVAILABLE, then move on on the other.
    apps["replica-a"].drain()
    for robot in robots:
        before = robot.client.session_id
        if home[id(robot)] == "replica-b":
            robot.finish_chunk()  # untouched by the loss
            assert robot.client.session_id == before
            continue
        with pytest.raises(PolicyError) as lost:
            robot.push()
        assert lost.value.code in (Code.NOT_FOUND, Code.UNAVAILABLE)
        fresh = _recover(robot)
        assert fresh.session_id != before and _holders(apps, fresh.session_id) == ["replica-b"]
        robot.finish_chunk()
        assert served["replica-b"].blocks[fresh.session_id] == robot.requests[fresh.session_id]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve_process(policy, tmp_path, name: str) -> tuple[subprocess.Popen, str]:
    """A real `tacforcing serve` process (gRPC only) of ``policy``'s weights, listening."""
    ckpt = save_checkpoint(tmp_path / "ckpt", policy.model, policy.norm)
    port = _free_port()
    tacforcing = str(Path(sys.executable).with_name("tacforcing"))
    proc = subprocess.Popen(
        [tacforcing, "serve", "--checkpoint", str(ckpt), "--grpc-port", str(port), "--zmq-port", "-1"]
        + ["--replica-id", name, "--max-wait-ms", "0"],
        env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"},
        stderr=subprocess.PIPE,
        text=True,
    )
    ends = time.monotonic() + 300
    while time.monotonic() < ends:
        line = proc.stderr.readline()
        assert line, "the server process ended before listening"
        if "gRPC listening" in line:
            return proc, f"127.0.0.1:{port}"
    raise AssertionError("the server process did not listen within 300 s")


def test_a_replica_killed_with_sigkill_loses_only_its_own_sessions(make_app, policy, nginx, tmp_path):
    proc, killed_address = _serve_process(policy, tmp_path, "replica-a")
    live = make_app(zmq=None, replica_id="replica-b", grace_s=0.0)
    robots: list[Robot] = []
    try:
        with NginxProxy(nginx, tmp_path, [killed_address, live.address("grpc")]) as proxy:
            on_live: dict[int, bool] = {}
            while min(sum(on_live.values()), len(on_live) - sum(on_live.values())) < 2:
                assert len(robots) < 24, f"24 sessions and still not two per replica: {on_live}"
                robot = Robot(proxy.address, policy, seed=len(robots))
                robots.append(robot)
                opened = robot.start()
                on_live[id(robot)] = live.store.lookup(opened.session_id) is not None
            for robot in robots:  # mid-chunk everywhere
                robot.push()
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
            for robot in robots:
                before = robot.client.session_id
                if on_live[id(robot)]:
                    robot.finish_chunk()  # untouched by the loss
                    assert robot.client.session_id == before
                    continue
                with pytest.raises(PolicyError) as lost:
                    robot.push()
                retryable = (Code.UNAVAILABLE, Code.NOT_FOUND)  # never INTERNAL: the link, not the server
                assert lost.value.code in retryable, lost.value
                fresh = _recover(robot)
                assert fresh.session_id != before and live.store.lookup(fresh.session_id) is not None
                robot.finish_chunk()
    finally:
        for robot in robots:
            robot.client.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
