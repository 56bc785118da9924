"""The transport-free core: ``handle(request, ctx) -> reply`` over a session store and a batcher.

Per session, requests run one at a time under the session's lock; sessions run in parallel and
meet only in the batcher. Sequence rule: a request must carry a sequence number above the
session's last; one equal to the last (same kind) gets the cached reply again, with nothing
recomputed. A session belongs to the principal that opened it (``ctx.principal``); an opening
named by ``request_id`` is found again by its retry. Nothing is stored unless the model call succeeded, so a failed request leaves the
session exactly as it was.
"""

from __future__ import annotations

import secrets
import socket
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from tacforcing.client.protocol import MAX_MESSAGE_BYTES
from tacforcing.client.protocol.errors import Code, PolicyError, precondition
from tacforcing.client.protocol.messages import (
    Block,
    EndSession,
    EndSessionReply,
    GetServerInfo,
    PushTactile,
    Reply,
    Request,
    ServedShapes,
    ServerInfo,
    StartChunk,
    Timing,
    describe_server,
)
from tacforcing.server.model import StreamState, TacForcingPolicy
from tacforcing.server.serving import validation
from tacforcing.server.serving.batcher import MicroBatcher
from tacforcing.server.serving.images import jpeg_supported
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.observe import NO_OBSERVER, Observer
from tacforcing.server.serving.options import AppOptions
from tacforcing.server.serving.sessions import Session, SessionStore


@dataclass(frozen=True)
class CoreLimits:
    max_message_bytes: int = MAX_MESSAGE_BYTES


def default_replica_id() -> str:
    """This process's name when none is given: the host name (a pod's name in Kubernetes) plus a
    random suffix, so two servers on one host differ too."""
    return f"{socket.gethostname()}-{secrets.token_hex(3)}"


class PolicyCore:
    def __init__(
        self,
        policy: TacForcingPolicy,
        store: SessionStore,
        batcher: MicroBatcher,
        limits: CoreLimits | None = None,
        observer: Observer = NO_OBSERVER,
        replica_id: str = "",
    ) -> None:
        self.policy, self.store, self.batcher = policy, store, batcher
        self.replica_id = replica_id or default_replica_id()  # ServerInfo.replica_id
        self.limits = limits or CoreLimits()
        self.observer = observer  # told of every reply and refusal (metrics, session logs)
        self.config = policy.config
        self._draining = threading.Event()

    # ---------------------------------------------------------------- entry point
    def handle(self, request: Request, ctx: CallContext | None = None) -> Reply:
        ctx = ctx or CallContext()
        try:
            reply = self._dispatch(request, ctx)
        except PolicyError as exc:
            self.observer.failed(ctx.transport, request, exc.code)
            raise
        except Exception:
            self.observer.failed(ctx.transport, request, Code.INTERNAL)
            raise
        self.observer.replied(ctx.transport, request, reply)
        return reply

    def refused(self, transport: str, code: Code, request: Request | None = None) -> None:
        """Tell the observers of a request refused before ``handle`` (bytes that do not decode, a
        wrong token, an ``x-session-id`` header that disagrees with the body), so the error metrics
        count every refusal; ``request`` is None where it never decoded."""
        self.observer.failed(transport, request, code)

    def _dispatch(self, request: Request, ctx: CallContext) -> Reply:
        if isinstance(request, GetServerInfo):
            return self.server_info()
        if isinstance(request, StartChunk):
            return self.start_chunk(request, ctx)
        if isinstance(request, PushTactile):
            return self.push_tactile(request, ctx)
        if isinstance(request, EndSession):
            return self.end_session(request, ctx)
        raise PolicyError(Code.INVALID_ARGUMENT, f"unknown request type {type(request).__name__}")

    def begin_drain(self) -> None:
        """Refuse new sessions (UNAVAILABLE); live sessions keep being served until stop."""
        self._draining.set()

    @property
    def draining(self) -> bool:
        return self._draining.is_set()

    # ---------------------------------------------------------------- requests
    def start_chunk(self, req: StartChunk, ctx: CallContext) -> Block:
        received = time.perf_counter()
        with self.batcher.arriving():
            obs, tactile = validation.validate_start(self.config, req)
            if req.session_id:
                known = self.store.get(req.session_id, ctx.principal)
            elif req.open_session_id:  # the client named the session: a retry finds it by that name
                known = self.store.lookup(req.open_session_id, ctx.principal)
            else:
                known = self.store.find(ctx.principal, req.request_id)
        if known is not None:
            return self._start_on(known, req, obs, tactile, ctx, received)
        if self.draining:
            raise PolicyError(Code.UNAVAILABLE, "server is draining: open the session elsewhere")
        session, new = self.store.open(ctx.principal, req.request_id, req.open_session_id)
        if not new:  # a retry of this opening arrived while the first was being opened
            return self._start_on(session, req, obs, tactile, ctx, received)
        try:
            return self._start_on(session, req, obs, tactile, ctx, received)
        except BaseException:  # the client never learnt this id: do not leave it behind
            self.store.discard(session.id)
            raise

    def _start_on(
        self,
        session: Session,
        req: StartChunk,
        obs: dict,
        tactile: np.ndarray | None,
        ctx: CallContext,
        received: float,
    ) -> Block:
        with session.lock:
            replay = self._replay_or_check(session, req.sequence, "start")
            if replay is not None:
                return replay
            seed = secrets.randbits(63) if req.seed is None else req.seed
            if "last_action" not in obs and session.last_reply is not None:  # unsaid: what we sent last
                obs = {**obs, "last_action": session.last_reply.actions[-1]}
            state, block, timing = self.batcher.start(obs, tactile, seed, ctx.deadline)
            reply = Block(
                session.id,
                req.sequence,
                session.chunk_id + 1,
                1,
                0,
                block,
                self.config.num_blocks == 1,
                seed,
                timing=_total(timing, received),
                flow_times=self.policy.unfinished_flow_times(state, 1),
            )
            self._commit(session, req.sequence, "start", reply, state)
            session.chunk_id, session.seed = reply.chunk_id, seed
        return reply

    def push_tactile(self, req: PushTactile, ctx: CallContext) -> Block:
        received = time.perf_counter()
        with self.batcher.arriving():
            tactile = validation.validate_push(self.config, req)
            session = self.store.get(req.session_id, ctx.principal)
        with session.lock:
            replay = self._replay_or_check(session, req.sequence, "push")
            if replay is not None:
                return replay
            state = self._current_state(session, req.chunk_id)
            state, block, timing = self.batcher.step(state, tactile, ctx.deadline)
            k = int(session.last_reply.block_index) + 1
            reply = Block(
                session.id,
                req.sequence,
                session.chunk_id,
                k,
                (k - 1) * self.config.block_size,
                block,
                k == self.config.num_blocks,
                session.seed,
                timing=_total(timing, received),
                flow_times=self.policy.unfinished_flow_times(state, k),
            )
            self._commit(session, req.sequence, "push", reply, state)
        return reply

    def end_session(self, req: EndSession, ctx: CallContext) -> EndSessionReply:
        session = self.store.get(req.session_id, ctx.principal)
        freed = session.nbytes()
        self.store.end(req.session_id, ctx.principal)
        return EndSessionReply(req.session_id, freed)

    # ---------------------------------------------------------------- helpers
    def _replay_or_check(self, session: Session, sequence: int, kind: str) -> Block | None:
        if session.closed:
            raise PolicyError(Code.NOT_FOUND, f"session {session.id!r} was ended or expired")
        if sequence == session.last_sequence and session.last_reply is not None:
            if kind != session.last_kind:
                raise precondition(f"sequence {sequence} was already used by a {session.last_kind} request")
            return session.last_reply.as_replay()
        if sequence <= session.last_sequence:
            raise precondition(f"stale sequence {sequence}: the session is at {session.last_sequence}")
        return None

    def _current_state(self, session: Session, chunk_id: int) -> StreamState:
        if session.state is None or session.last_reply is None:
            raise precondition("no chunk in progress: send StartChunk first")
        if chunk_id != session.chunk_id:
            raise precondition(f"chunk_id {chunk_id} is not the current chunk {session.chunk_id}")
        if session.last_reply.last_block:
            raise precondition(
                f"chunk {chunk_id} is finished (all {self.config.num_blocks} blocks sent): send StartChunk"
            )
        return session.state

    @staticmethod
    def _commit(session: Session, sequence: int, kind: str, reply: Block, state: StreamState) -> None:
        if session.closed:  # evicted or ended while the model ran: drop the result
            raise PolicyError(Code.NOT_FOUND, f"session {session.id!r} was ended or expired")
        session.state, session.last_reply = state, reply
        session.last_sequence, session.last_kind = sequence, kind

    def server_info(self) -> ServerInfo:
        cfg = self.config
        shapes = ServedShapes(
            {cam: validation.image_shape(cfg) for cam in cfg.cameras},
            (cfg.proprio_dim,),
            validation.tactile_shape(cfg),
            cfg.uses_tactile,
            cfg.tactile_source == "refreshed",
        )
        encodings = ("raw", "jpeg") if jpeg_supported() else ("raw",)
        return describe_server(
            cfg,
            shapes,
            self.store,
            self.policy.model_id,
            str(self.policy.device),
            self.limits.max_message_bytes,
            encodings,
            self.replica_id,
        )


def _total(timing: Timing, received: float) -> Timing:
    return replace(timing, total_us=int((time.perf_counter() - received) * 1e6))


def new_core(
    policy: TacForcingPolicy,
    store: SessionStore,
    batching: bool = AppOptions.batching,
    max_batch: int = AppOptions.max_batch,
    max_wait_s: float = AppOptions.max_wait_s,
    limits: CoreLimits | None = None,
    replica_id: str = "",
) -> PolicyCore:
    """A core with its leader/follower batcher (serial when ``batching`` is off)."""
    batcher = MicroBatcher(policy, max_batch if batching else 1, max_wait_s if batching else 0.0)
    return PolicyCore(policy, store, batcher, limits, replica_id=replica_id)
