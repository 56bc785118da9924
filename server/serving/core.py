"""The transport-free core: ``handle(request, ctx) -> reply`` over a session store and a batcher.

Per session, requests run one at a time under the session's lock; sessions run in parallel and
meet only in the batcher. A request is served in two halves around its model job: ``prepare``
(validate, find the session, take its lock, check the sequence) and ``finish`` (build the block,
store it, release the lock). ``handle`` does both for one request on the caller's thread;
``handle_many`` does them for several requests of one thread (the ZeroMQ listener's), whose jobs
share model calls. Sequence rule: a request must carry a sequence number above the
session's last; one equal to the last (same kind) gets the cached reply again, with nothing
recomputed. A session belongs to the principal that opened it (``ctx.principal``); an opening
named by ``request_id`` is found again by its retry. Nothing is stored unless the model call succeeded, so a failed request leaves the
session exactly as it was.
"""

from __future__ import annotations

import logging
import secrets
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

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
from tacforcing.server.serving.jobs import Job, Kind, StartJob, StepJob
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.observe import NO_OBSERVER, Observer
from tacforcing.server.serving.options import AppOptions
from tacforcing.server.serving.sessions import Session, SessionStore
from tacforcing.server.serving.threads import CallThreads

log = logging.getLogger(__name__)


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

    # ---------------------------------------------------------------- entry points
    def handle(self, request: Request, ctx: CallContext | None = None) -> Reply:
        """Serve one request on the caller's thread (it leads or follows in the batcher)."""
        ctx = ctx or CallContext()
        try:
            reply = self._serve(request, ctx)
        except PolicyError as exc:
            self.observer.failed(ctx.transport, request, exc.code)
            raise
        except Exception:
            self.observer.failed(ctx.transport, request, Code.INTERNAL)
            raise
        self.observer.replied(ctx.transport, request, reply)
        return reply

    def _serve(self, request: Request, ctx: CallContext) -> Reply:
        """One request's reply: prepared, its model job run, finished (the observers not told)."""
        reply = self.prepare(request, ctx)
        if isinstance(reply, Pending):
            try:
                self.batcher.run_all([reply.job])
            finally:  # whatever happened, the session's lock is released
                reply = self.finish(reply)
        return reply

    def handle_many(
        self,
        calls: Sequence[tuple[Request, CallContext]],
        on_reply: Callable[[int, Reply | PolicyError], None] | None = None,
    ) -> list[Reply | PolicyError]:
        """Serve several requests from one thread, their model work in shared calls: the reply or
        the error of each, in order. ``on_reply(i, outcome)`` gets each one as soon as it is ready
        (when its own model call ends), on this thread. Requests of one session are served one
        after the other (a retry after the original, an end after the push), never in the same
        call."""
        out: list[Reply | PolicyError | None] = [None] * len(calls)

        def done(i: int, outcome: Reply | PolicyError) -> None:
            out[i] = outcome
            if on_reply is not None:
                on_reply(i, outcome)

        if len(calls) == 1:  # the common case, without the rounds' bookkeeping
            done(0, self._guarded(calls[0], self._serve))
            return out  # type: ignore[return-value]
        todo = list(range(len(calls)))
        while todo:
            now, todo = _one_per_session([calls[i][0] for i in todo], todo)
            self._serve_round(calls, now, done)
        return out  # type: ignore[return-value]

    def _serve_round(
        self,
        calls: Sequence[tuple[Request, CallContext]],
        now: list[int],
        done: Callable[[int, Reply | PolicyError], None],
    ) -> None:
        """``calls[i]`` for ``i`` in ``now`` (one per session): their model jobs in one ``run_all``."""
        pending: dict[int, Pending] = {}
        for i in now:
            reply = self._guarded(calls[i], self.prepare)
            if isinstance(reply, Pending):
                pending[i] = reply
            else:
                done(i, reply)
        index, finished = {id(p.job): i for i, p in pending.items()}, set()

        def finish(i: int) -> None:
            finished.add(i)
            done(i, self._guarded(calls[i], lambda _r, _c: self.finish(pending[i])))

        try:
            self.batcher.run_all(
                [p.job for p in pending.values()], on_done=lambda job: finish(index[id(job)])
            )
        finally:  # whatever happened, every session's lock is released
            for i in pending:
                if i not in finished:
                    finish(i)

    def _guarded(self, call: tuple[Request, CallContext], step: Callable) -> Reply | Pending | PolicyError:
        """``step(request, ctx)``, with a failure as the error to send (and told to the observers)."""
        request, ctx = call
        try:
            reply = step(request, ctx)
        except PolicyError as exc:
            self.observer.failed(ctx.transport, request, exc.code)
            return exc
        except Exception:
            log.exception("internal error serving %s", type(request).__name__)
            self.observer.failed(ctx.transport, request, Code.INTERNAL)
            return PolicyError(Code.INTERNAL, "internal server error")
        if not isinstance(reply, Pending):
            self.observer.replied(ctx.transport, request, reply)
        return reply

    def refused(self, transport: str, code: Code, request: Request | None = None) -> None:
        """Tell the observers of a request refused before ``handle`` (bytes that do not decode, a
        wrong token, an ``x-session-id`` header that disagrees with the body), so the error metrics
        count every refusal; ``request`` is None where it never decoded."""
        self.observer.failed(transport, request, code)

    def prepare(self, request: Request, ctx: CallContext) -> Reply | Pending:
        """A request's reply when it needs no model call (server info, an end, a replay), else its
        :class:`Pending`, holding the session's lock until :meth:`finish`."""
        if isinstance(request, GetServerInfo):
            return self.server_info()
        if isinstance(request, StartChunk):
            return self._prepare_start(request, ctx)
        if isinstance(request, PushTactile):
            return self._prepare_push(request, ctx)
        if isinstance(request, EndSession):
            return self.end_session(request, ctx)
        raise PolicyError(Code.INVALID_ARGUMENT, f"unknown request type {type(request).__name__}")

    def finish(self, pending: Pending) -> Block:
        """The block of a pending request whose model job has run; stores it in the session and
        releases the session's lock (on failure the session is as before, a new one discarded)."""
        session, job = pending.lease.session, pending.job
        try:
            try:
                if job.error is not None:
                    raise job.error
                if job.result is None:
                    raise PolicyError(Code.INTERNAL, "the model call was interrupted")
                reply = self._block_reply(pending, *job.result)
                self._commit(session, pending.sequence, job.kind, reply, job.result[0])
                if job.kind is Kind.START:
                    session.chunk_id, session.seed = reply.chunk_id, reply.seed
            finally:
                pending.lease.release()
        except BaseException:
            if pending.opened:  # the client never learnt this id: do not leave it behind
                self.store.discard(session.id)
            raise
        return reply

    def begin_drain(self) -> None:
        """Refuse new sessions (UNAVAILABLE); live sessions keep being served until stop."""
        self._draining.set()

    @property
    def draining(self) -> bool:
        return self._draining.is_set()

    # ---------------------------------------------------------------- requests
    def _prepare_start(self, req: StartChunk, ctx: CallContext) -> Block | Pending:
        received = time.perf_counter()
        with self.batcher.arriving():
            obs, tactile = validation.validate_start(self.config, req)
            if req.session_id:
                known = self.store.get(req.session_id, ctx.principal)
            elif req.open_session_id:  # the client named the session: a retry finds it by that name
                known = self.store.lookup(req.open_session_id, ctx.principal)
            else:
                known = self.store.find(ctx.principal, req.request_id)
        opened = False
        if known is None:
            if self.draining:
                raise PolicyError(Code.UNAVAILABLE, "server is draining: open the session elsewhere")
            # not new: a retry of this opening arrived while the first was being opened
            known, opened = self.store.open(ctx.principal, req.request_id, req.open_session_id)
        try:
            return self._locked_start(known, req, obs, tactile, ctx, received, opened)
        except BaseException:
            if opened:
                self.store.discard(known.id)
            raise

    def _locked_start(
        self,
        session: Session,
        req: StartChunk,
        obs: dict,
        tactile: np.ndarray | None,
        ctx: CallContext,
        received: float,
        opened: bool,
    ) -> Block | Pending:
        with Lease(session) as lease:  # handed to the Pending until finish; released here otherwise
            replay = self._replay_or_check(session, req.sequence, Kind.START)
            if replay is not None:
                return replay
            seed = secrets.randbits(63) if req.seed is None else req.seed
            if "last_action" not in obs and session.last_reply is not None:  # unsaid: what we sent last
                obs = {**obs, "last_action": session.last_reply.actions[-1]}
            job = StartJob(obs, tactile, seed, ctx.deadline)
            return Pending(lease.hand_over(), req.sequence, job, received, opened, seed)

    def _prepare_push(self, req: PushTactile, ctx: CallContext) -> Block | Pending:
        received = time.perf_counter()
        with self.batcher.arriving():
            tactile = validation.validate_push(self.config, req)
            session = self.store.get(req.session_id, ctx.principal)
        with Lease(session) as lease:  # handed to the Pending until finish; released here otherwise
            replay = self._replay_or_check(session, req.sequence, Kind.PUSH)
            if replay is not None:
                return replay
            state = self._current_state(session, req.chunk_id)
            job = StepJob(state, tactile, ctx.deadline)
            return Pending(lease.hand_over(), req.sequence, job, received, False, session.seed)

    def _block_reply(self, pending: Pending, state: StreamState, block: np.ndarray, timing: Timing) -> Block:
        session, cfg = pending.lease.session, self.config
        if pending.job.kind is Kind.START:
            k, chunk_id = 1, session.chunk_id + 1
        else:
            k, chunk_id = int(session.last_reply.block_index) + 1, session.chunk_id  # type: ignore[union-attr]
        return Block(
            session.id,
            pending.sequence,
            chunk_id,
            k,
            (k - 1) * cfg.block_size,
            block,
            k == cfg.num_blocks,
            pending.seed,
            timing=Timing(
                timing.queue_us,
                timing.compute_us,
                int((time.perf_counter() - pending.received) * 1e6),
                timing.batch_size,
            ),
            flow_times=self.policy.unfinished_flow_times(state, k),
        )

    def end_session(self, req: EndSession, ctx: CallContext) -> EndSessionReply:
        session = self.store.get(req.session_id, ctx.principal)
        freed = session.nbytes()
        self.store.end(req.session_id, ctx.principal)
        return EndSessionReply(req.session_id, freed)

    # ---------------------------------------------------------------- internals
    def _replay_or_check(self, session: Session, sequence: int, kind: Kind) -> Block | None:
        if session.closed:
            raise PolicyError(Code.NOT_FOUND, f"session {session.id!r} was ended or expired")
        if sequence == session.last_sequence and session.last_reply is not None:
            if kind is not session.last_kind:
                used = session.last_kind.value if session.last_kind else "another"
                raise precondition(f"sequence {sequence} was already used by a {used} request")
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
    def _commit(session: Session, sequence: int, kind: Kind, reply: Block, state: StreamState) -> None:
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


class Lease:
    """A session's lock from take to release: taken when the lease is made, released once, by
    :meth:`release` or at the end of its ``with`` block unless :meth:`hand_over` passed it on (to
    the :class:`Pending` that holds it until :meth:`PolicyCore.finish`)."""

    __slots__ = ("session", "_held", "_handed")

    def __init__(self, session: Session) -> None:
        session.lock.acquire()
        self.session, self._held, self._handed = session, True, False

    def __enter__(self) -> Lease:
        return self

    def __exit__(self, *_: object) -> None:
        if not self._handed:
            self.release()

    def hand_over(self) -> Lease:
        self._handed = True
        return self

    def release(self) -> None:
        if self._held:
            self._held = False
            self.session.lock.release()


@dataclass(eq=False, slots=True)
class Pending:
    """A start or push that needs its model call: prepared under its session's lease, which it
    holds until :meth:`PolicyCore.finish`; ``job.kind`` says which."""

    lease: Lease
    sequence: int
    job: Job
    received: float  # when the request reached the core (a reply's total_us counts from here)
    opened: bool  # this request opened the session: it is discarded if the request fails
    seed: int


def _session_key(request: Request) -> str | None:
    """What a request's session is known by before it is looked up (None: a fresh, unnamed open)."""
    if isinstance(request, StartChunk):
        named = request.session_id or request.open_session_id
        return named or (f"request:{request.request_id}" if request.request_id else None)
    return getattr(request, "session_id", None) or None


def _one_per_session(requests: Sequence[Request], indices: list[int]) -> tuple[list[int], list[int]]:
    """Split ``indices`` into those served now (at most one per session) and those left for later."""
    now, later, seen = [], [], set()
    for request, i in zip(requests, indices, strict=True):
        key = _session_key(request)
        if key is not None and key in seen:
            later.append(i)
            continue
        if key is not None:
            seen.add(key)
        now.append(i)
    return now, later


def new_core(
    policy: TacForcingPolicy,
    store: SessionStore,
    batching: bool = AppOptions.batching,
    max_batch: int = AppOptions.max_batch,
    max_wait_s: float = AppOptions.max_wait_s,
    limits: CoreLimits | None = None,
    replica_id: str = "",
    parallel_from: int | None = AppOptions.parallel_from,
) -> PolicyCore:
    """A core with its leader/follower batcher (serial when ``batching`` is off); model calls
    over fewer than ``parallel_from`` sessions run on one torch thread (None: threads untouched)."""
    threads = None if parallel_from is None else CallThreads(parallel_from)
    if threads is not None and threads.most == 1:
        threads = None  # one thread for every call: nothing to set
    batcher = MicroBatcher(policy, max_batch if batching else 1, max_wait_s if batching else 0.0, threads)
    return PolicyCore(policy, store, batcher, limits, replica_id=replica_id)
