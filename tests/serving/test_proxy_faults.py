"""Through a TCP proxy that delays, drops and cuts, over both transports: every block of the session
reaches the client exactly once and in order (retries replay, never skip or repeat), and no
opening leaves a second session behind."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.robots.base import Observation
from tacforcing.client.transports import TRANSPORTS, open_transport
from tests.serving.helpers import episode_inputs
from tests.tcp_proxy import FaultProxy

OPTIONS = ClientOptions(timeout_s=1.0, budget_s=3.0, retries=3, backoff_s=0.01)  # room for a loaded machine


def _faults(proxy: FaultProxy, stop: threading.Event, received: Callable[[], int]) -> None:
    """Delay, drop, cut, in turn, until ``stop``; after each cut the link stays clean until the client
    has received two more blocks, so every cycle is survived on a loaded machine too (the gRPC leg
    used to spend every clean window reconnecting and got nothing through)."""
    while not stop.is_set():
        proxy.delay_s = 0.05
        stop.wait(0.4)
        proxy.delay_s, proxy.dropping = 0.0, True
        stop.wait(0.5)
        proxy.dropping = False
        proxy.cut()
        resume_at = received() + 2
        while received() < resume_at and not stop.wait(0.02):
            pass


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_blocks_arrive_exactly_once_in_order_through_faults(app, policy, transport):
    upstream = int(app.address(transport).rsplit(":", 1)[1])
    proxy = FaultProxy(upstream)
    client = PolicyClient(lambda: open_transport(transport, f"127.0.0.1:{proxy.port}"), OPTIONS)
    obs, frames = episode_inputs(policy.config, 0)
    robot_obs = Observation(obs["images"], obs["proprio"], obs["instruction"])
    stop = threading.Event()
    faults = threading.Thread(target=_faults, args=(proxy, stop, lambda: len(got)), daemon=True)
    got: list[tuple[str, int, int, int]] = []  # (session, chunk, block, sequence) as received
    deadline = time.monotonic() + 120.0  # a bound for a broken build, far above a loaded machine's need
    try:
        client.info = client.transport.server_info(10.0)  # the first connection, on a loaded machine
        faults.start()
        need_start = True
        while len(got) < 40 and time.monotonic() < deadline:
            try:
                if need_start:
                    block = client.start_chunk(robot_obs, frames[0], seed=len(got))
                else:
                    block = client.push_tactile(frames[client.last.block_index])
            except PolicyError:
                need_start = True
                client.reconnect()
                continue
            got.append((block.session_id, block.chunk_id, block.block_index, block.sequence))
            need_start = block.last_block
    finally:
        stop.set()
        if faults.is_alive():
            faults.join(10)
        proxy.close()
        client.close()
    assert (
        len(got) >= 40 and proxy.counts["cut"] >= 1 and proxy.counts["dropped"] + proxy.counts["delayed"] > 0
    )
    assert len({s for s, *_ in got}) == 1 and len(app.store) == 1  # one session, whatever was lost
    seen = set()
    for (_, c0, k0, q0), (_, c1, k1, q1) in zip(got, got[1:], strict=False):
        assert q1 > q0  # a new request each time: a replay is received once, never twice
        assert (c1 == c0 and k1 == k0 + 1) or (c1 > c0 and k1 == 1)  # in order: no block skipped
    for _, c, k, _ in got:
        assert (c, k) not in seen
        seen.add((c, k))
