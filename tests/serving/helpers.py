"""What the serving tests share: episode inputs, the offline reference, the real client
transports with short call signatures, streaming a chunk."""

from __future__ import annotations

import threading
import time

import numpy as np
import torch

from tacforcing.client.protocol.messages import Block, ServerInfo, StartChunk
from tacforcing.client.transports import Security, open_transport
from tacforcing.server.model import fake_observation

TIMEOUT_S = 10.0


class Wire:
    """The robot client's own transport (gRPC or ZeroMQ), called the way these tests read best."""

    def __init__(self, transport: str, address: str, token: str | None = None) -> None:
        self.transport = open_transport(transport, address, Security(token=token))

    def info(self) -> ServerInfo:
        return self.transport.server_info(TIMEOUT_S)

    def start(
        self,
        obs: dict,
        tactile: np.ndarray | None,
        sequence: int,
        session_id: str = "",
        seed: int | None = None,
    ) -> Block:
        request = StartChunk(
            session_id, sequence, obs["images"], obs["proprio"], obs["instruction"], tactile, seed
        )
        return self.transport.start_chunk(request, TIMEOUT_S)

    def push(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None) -> Block:
        return self.transport.push_tactile(session_id, sequence, chunk_id, tactile, TIMEOUT_S)

    def end(self, session_id: str) -> int:
        return self.transport.end_session(session_id, TIMEOUT_S)

    def close(self) -> None:
        self.transport.close()


def episode_inputs(config, seed: int):
    """A start observation and K tactile frames (frame 0 at the start, frame k-1 before block k)."""
    rng = np.random.default_rng(seed)
    obs, _ = fake_observation(config, rng)
    frames = [fake_observation(config, rng)[1] for _ in range(config.num_blocks)]
    return obs, frames


def reference_chunk(policy, obs, frames, seed: int) -> np.ndarray:
    """The model's offline reference for one chunk, in robot units: (H, d_a)."""
    frames_t = torch.from_numpy(np.stack(frames))[None]
    ref = policy.model.sample_reference(policy.context_inputs([obs]), frames_t, policy.initial_noise([seed]))
    return policy.norm.unnormalize_actions(ref[0].numpy())


def stream_chunk(client: Wire, obs, frames, seed: int, session_id: str = "", first_sequence: int = 1):
    """start + K-1 pushes; returns the blocks received."""
    blocks = [client.start(obs, frames[0], first_sequence, session_id=session_id, seed=seed)]
    for k in range(1, len(frames)):
        b = blocks[-1]
        blocks.append(client.push(b.session_id, b.sequence + 1, b.chunk_id, frames[k]))
    return blocks


class GatedPolicy:
    """A policy whose model calls wait for ``gate`` (set by default) and record the calling thread:
    batching tests hold one call running while others queue, without timing anything."""

    def __init__(self, policy) -> None:
        self._policy = policy
        self.gate, self.entered = threading.Event(), threading.Event()
        self.gate.set()
        self.threads: list[int] = []

    def __getattr__(self, name: str):
        return getattr(self._policy, name)

    def step_batch(self, states, tactiles):
        self.threads.append(threading.get_ident())
        self.entered.set()
        assert self.gate.wait(60), "gate never opened"
        return self._policy.step_batch(states, tactiles)


def wait_until(predicate, limit_s: float = 60.0) -> None:
    """Poll ``predicate`` until true (a bound against hanging, not a timing assertion)."""
    end = time.monotonic() + limit_s
    while not predicate():
        assert time.monotonic() < end, "condition never became true"
        time.sleep(0.001)
