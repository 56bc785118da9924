"""``PolicyClient``: one session over any :class:`~tacforcing.client.api.PolicyTransport`.

It owns the session id, the sequence numbers and the chunk bookkeeping. Each request gets one
sequence number; a retry (on UNAVAILABLE, with exponential backoff, inside the request's budget)
sends the same number again, so a server that already computed the block answers from its cache
and the schedule never advances twice. An opening StartChunk carries a ``request_id`` that the
client keeps until the opening's reply arrives: a reply lost on the way back and the next start
then land on the session the server already opened, never on a second one. The same random string
is the ``open_session_id`` the session is asked to take, so the gRPC transport can send the session
id in the ``x-session-id`` header from the opening on and a proxy routes every call, the opening
included, to the replica that holds the session.
"""

from __future__ import annotations

import logging
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TypeVar

import numpy as np

from tacforcing.client.api import (
    Block,
    Code,
    PolicyError,
    PolicyTransport,
    ServerInfo,
    StartRequest,
)
from tacforcing.client.compat import check_compatible
from tacforcing.client.images import encode_images
from tacforcing.client.robots.base import Observation, RobotSpec

log = logging.getLogger("tacforcing.client")
T = TypeVar("T")


@dataclass(frozen=True)
class ClientOptions:
    timeout_s: float = 1.0  # deadline of one attempt
    budget_s: float = 2.0  # all attempts of one request together
    retries: int = 4  # extra attempts on UNAVAILABLE
    backoff_s: float = 0.02  # first pause between attempts, doubled each time
    max_backoff_s: float = 0.5
    image_encoding: str = "raw"  # "raw" | "jpeg"
    jpeg_quality: int = 90


class PolicyClient:
    """Talks to one policy server for one robot. Not thread-safe: one request at a time."""

    def __init__(self, connect: Callable[[], PolicyTransport], options: ClientOptions | None = None) -> None:
        self._connect = connect
        self.options = options or ClientOptions()
        self.transport: PolicyTransport = connect()
        self.info: ServerInfo | None = None
        self.session_id = ""
        self.sequence = 0  # last sequence number used
        self.chunk_id = 0
        self.last: Block | None = None
        self.retries = 0  # attempts repeated on UNAVAILABLE, over the client's life
        self._opening = ""  # request_id of an opening whose reply has not arrived yet
        self._warned_instruction = False

    # ---------------------------------------------------------------- connection
    def server_info(self) -> ServerInfo:
        self.info = self._retrying(self.transport.server_info)
        return self.info

    def check(self, spec: RobotSpec) -> ServerInfo:
        """Fetch the server info and raise ``PolicyError(INCOMPATIBLE)`` unless it fits ``spec``."""
        info = self.server_info()
        check_compatible(info, spec, self.options.image_encoding)
        return info

    def reconnect(self) -> None:
        """A fresh transport (new channel / socket); the session id is kept and tried first."""
        try:
            self.transport.close()
        finally:
            self.transport = self._connect()
        self.last = None  # the current chunk cannot be trusted: the next request must be a start

    def close(self) -> None:
        self.transport.close()

    # ---------------------------------------------------------------- session
    def start_chunk(
        self,
        obs: Observation,
        tactile: np.ndarray | None,
        seed: int | None = None,
        last_action: np.ndarray | None = None,
    ) -> Block:
        """Start a new chunk (opening a session when there is none, or when the server lost ours).
        ``last_action``: the target the robot commands now (None at an episode's start); sent to a
        server whose model reads it (``ServerInfo.reads_last_action``), so a reopened session starts
        from the grip the robot holds, not from nothing."""
        info = self._info()
        images = encode_images(obs.images, self.options.image_encoding, self.options.jpeg_quality)
        tactile = _float32(tactile) if info.tactile_on_start else None
        proprio = _float32(obs.proprio)
        instruction = self._instruction(obs.instruction, info.max_instruction_bytes)
        held = _float32(last_action) if last_action is not None and info.reads_last_action else None
        request = StartRequest(
            self.session_id, 0, images, proprio, instruction, tactile, seed, last_action=held
        )
        try:
            block = self._start(request)
        except PolicyError as exc:
            if exc.code is not Code.NOT_FOUND or not self.session_id:
                raise
            log.warning(
                "session %s is gone on the server (%s): opening a new one", self.session_id, exc.message
            )
            self.session_id = ""
            block = self._start(replace(request, session_id=""))
        self.session_id, self.chunk_id = block.session_id, block.chunk_id
        self._opening = ""
        return block

    def _start(self, request: StartRequest) -> Block:
        if not request.session_id:  # an opening: named, so that its retry finds the same session
            # The name is also the session's id (a proxy routes the opening by it, x-session-id).
            self._opening = self._opening or secrets.token_hex(16)
            request = replace(request, request_id=self._opening, open_session_id=self._opening)
        request = replace(request, sequence=self._next_sequence())
        try:
            block = self._retrying(lambda t: self.transport.start_chunk(request, t))
        except PolicyError as exc:
            if exc.code is Code.RESOURCE_EXHAUSTED and not request.session_id:
                # Refused, so nothing was opened: the next try draws a new id, which a proxy may
                # route to another replica (the same id would always meet the same full one).
                self._opening = ""
            raise
        return self._accept(block, request.sequence, 1)

    def push_tactile(self, tactile: np.ndarray | None) -> Block:
        """The touch felt during the block just played; returns the next block of the chunk."""
        last = self.last
        if last is None or last.last_block:
            raise PolicyError(Code.FAILED_PRECONDITION, "no unfinished chunk: call start_chunk")
        tactile = _float32(tactile) if self._info().tactile_on_push else None
        seq = self._next_sequence()
        block = self._retrying(
            lambda t: self.transport.push_tactile(self.session_id, seq, last.chunk_id, tactile, t)
        )
        return self._accept(block, seq, last.block_index + 1)

    def end_session(self) -> int:
        """Free the session on the server (bytes freed; 0 when there was none)."""
        if not self.session_id:
            return 0
        session, self.session_id, self.last = self.session_id, "", None
        return self._retrying(lambda t: self.transport.end_session(session, t))

    # ---------------------------------------------------------------- internals
    def _info(self) -> ServerInfo:
        return self.info if self.info is not None else self.server_info()

    def _next_sequence(self) -> int:
        self.sequence += 1
        return self.sequence

    def _accept(self, block: Block, sequence: int, block_index: int) -> Block:
        info = self._info()
        if block.sequence != sequence or block.block_index != block_index:
            raise PolicyError(
                Code.INTERNAL,
                f"reply for sequence {block.sequence} block {block.block_index}, "
                f"expected {sequence} / {block_index}",
            )
        if block.actions.shape != (info.block_size, info.action_dim):
            raise PolicyError(
                Code.INTERNAL,
                f"reply actions {list(block.actions.shape)}, expected ({info.block_size}, {info.action_dim})",
            )
        self.last = block
        return block

    def _instruction(self, text: str, max_bytes: int) -> str:
        """The first ``max_bytes`` of ``text``: all the model reads, as its training read them (the
        trainer cuts demonstrations' instructions at the same limit). Said once, at INFO: a
        warning about a model property nobody at the robot can change is noise."""
        raw = text.encode("utf-8")
        if len(raw) <= max_bytes:
            return text
        if not self._warned_instruction:
            log.info("instruction is %d UTF-8 bytes; the model reads the first %d", len(raw), max_bytes)
            self._warned_instruction = True
        return raw[:max_bytes].decode("utf-8", errors="ignore")

    def _retrying(self, call: Callable[[float], T]) -> T:
        """``call(timeout_s)`` with retries on UNAVAILABLE inside ``options.budget_s``; sets ``rtt_s``."""
        opt = self.options
        deadline = time.monotonic() + opt.budget_s
        pause = opt.backoff_s
        for attempt in range(opt.retries + 1):
            left = deadline - time.monotonic()
            if left <= 0:
                break
            sent = time.perf_counter()
            try:
                result = call(min(opt.timeout_s, left))
            except PolicyError as exc:
                if not exc.retryable or attempt == opt.retries:
                    raise
                self.retries += 1
                time.sleep(max(0.0, min(pause, deadline - time.monotonic())))
                pause = min(pause * 2, opt.max_backoff_s)
                continue
            return replace(result, rtt_s=time.perf_counter() - sent) if isinstance(result, Block) else result
        raise PolicyError(
            Code.DEADLINE_EXCEEDED, f"no answer within the request budget of {opt.budget_s:g} s"
        )


def _float32(array: np.ndarray | None) -> np.ndarray | None:
    """Proprio and touch travel as float32, whatever the robot's driver returns."""
    return None if array is None else np.asarray(array, np.float32)
