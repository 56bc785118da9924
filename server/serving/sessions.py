"""The session store: id -> session, with a lock per session, idle TTL, an age cap and a size cap.

Each session belongs to the principal that opened it (``owner``); another principal is refused
(PERMISSION_DENIED) before anything of the session is read or refreshed. An opening may be named by
the client (``request_id``): the store remembers (owner, request_id) -> session for the session's
life, so a retried opening finds the session it already opened instead of leaving a second one.

A full store refuses new sessions (RESOURCE_EXHAUSTED) instead of evicting a live one: evicting
would silently lose another robot's state. Full means ``max_sessions`` open, or — with a memory
budget ``max_bytes`` — one more session of the largest retained size (a VLM prefix is large) would
not fit, so the server refuses before it runs out of memory. Expired sessions are swept on every open and by
:meth:`SessionStore.sweep` (the server calls it periodically). The clock is injectable for tests.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Block
from tacforcing.server.model import StreamState
from tacforcing.server.serving.jobs import Kind
from tacforcing.server.serving.options import AppOptions

log = logging.getLogger("tacforcing.serve.sessions")
Clock = Callable[[], float]
_TOMBSTONES = 1024  # recently evicted ids remembered, so a client hears "expired", not "unknown"


@dataclass
class Session:
    """Mutable per-session record; only touched while holding ``lock``."""

    id: str
    created: float
    last_used: float
    owner: str = ""  # the principal that opened it (auth.ANONYMOUS without auth)
    request_id: str = ""  # the client's name for the opening ("" = unnamed)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    chunk_id: int = 0
    seed: int = 0
    state: StreamState | None = None  # None before the first chunk
    last_sequence: int = 0
    last_kind: Kind | None = None  # which request produced last_reply
    last_reply: Block | None = None
    closed: bool = False  # set when evicted or ended while a request waited for the lock

    def nbytes(self) -> int:
        state = 0 if self.state is None else self.state.nbytes()
        reply = 0 if self.last_reply is None else self.last_reply.actions.nbytes
        return state + reply


class SessionStore:
    def __init__(
        self,
        max_sessions: int = AppOptions.max_sessions,
        ttl_s: float = AppOptions.session_ttl_s,
        max_age_s: float = AppOptions.max_session_age_s,
        clock: Clock = time.monotonic,
        max_bytes: int | None = None,
        session_bytes: int = 0,
    ) -> None:
        self.max_sessions, self.ttl_s, self.max_age_s = max_sessions, ttl_s, max_age_s
        # Retained bytes of all sessions at most (None: no cap), and what one session retains: the
        # caller's estimate, raised to the largest session seen.
        self.max_bytes, self.session_bytes = max_bytes, session_bytes
        self.clock = clock
        self._sessions: dict[str, Session] = {}
        self._gone: OrderedDict[str, str] = OrderedDict()  # id -> why it went
        self._named: dict[tuple[str, str], Session] = {}  # (owner, request_id) -> live session
        self._lock = threading.Lock()
        self.evictions = 0  # sessions expired (idle TTL or age cap), over the store's life

    def __len__(self) -> int:
        return len(self._sessions)

    def open(self, owner: str = "", request_id: str = "", session_id: str = "") -> tuple[Session, bool]:
        """The session named (owner, ``request_id``) or ``session_id`` if it is live, else a new,
        empty one (with ``session_id`` as its id when given, else a random one); the flag says
        whether it is new (RESOURCE_EXHAUSTED when the store is full of live sessions;
        PERMISSION_DENIED when ``session_id`` is another owner's live session)."""
        self.sweep()
        now = self.clock()
        with self._lock:
            named = self._named.get((owner, request_id)) if request_id else None
            named = self._sessions.get(session_id) if session_id else named
            if named is not None and named.owner != owner:
                raise PolicyError(
                    Code.PERMISSION_DENIED, f"session {session_id[:64]!r} belongs to another principal"
                )
            if named is not None:
                named.last_used = now
                return named, False
            if len(self._sessions) >= self.max_sessions:
                raise PolicyError(
                    Code.RESOURCE_EXHAUSTED,
                    f"server is at its limit of {self.max_sessions} sessions; retry later",
                )
            self._check_memory()
            session = Session(session_id or secrets.token_hex(16), now, now, owner, request_id)
            self._sessions[session.id] = session
            if request_id:
                self._named[(owner, request_id)] = session
        log.info("session opened", extra={"session": session.id})
        return session, True

    def find(self, owner: str, request_id: str) -> Session | None:
        """The live session that ``owner`` opened under ``request_id`` (no side effects)."""
        with self._lock:
            return self._named.get((owner, request_id)) if request_id else None

    def lookup(self, session_id: str, principal: str = "") -> Session | None:
        """:meth:`get`, but None where it would say NOT_FOUND."""
        try:
            return self.get(session_id, principal)
        except PolicyError as exc:
            if exc.code is Code.NOT_FOUND:
                return None
            raise

    def get(self, session_id: str, principal: str = "") -> Session:
        """The live session (NOT_FOUND when unknown, ended or expired; PERMISSION_DENIED when another
        principal opened it, with nothing of it touched); refreshes its idle timer."""
        now = self.clock()
        with self._lock:
            session = self._sessions.get(session_id)
            if session is not None and session.owner != principal:
                raise PolicyError(
                    Code.PERMISSION_DENIED, f"session {session_id[:64]!r} belongs to another principal"
                )
            why = self._expiry(session, now) if session is not None else None
            if why is not None:
                self._remove(session, why, evicted=True)
            if session is None or why is not None:
                gone = why or self._gone.get(session_id)
                # At most 64 characters of a client's string go back to it in a message.
                raise PolicyError(Code.NOT_FOUND, f"session {session_id[:64]!r} " + (gone or "is unknown"))
            session.last_used = now
        return session

    def end(self, session_id: str, principal: str = "") -> Session:
        session = self.get(session_id, principal)
        with self._lock:
            self._remove(session, "was ended")
        return session

    def discard(self, session_id: str) -> None:
        """Drop a session if it is still there (no error when it is not)."""
        with self._lock:
            session = self._sessions.get(session_id)
            if session is not None:
                self._remove(session, "was discarded")

    def sweep(self) -> int:
        """Evict idle and over-age sessions; returns how many went."""
        now = self.clock()
        with self._lock:
            expired = [(s, why) for s in self._sessions.values() if (why := self._expiry(s, now))]
            for session, why in expired:
                self._remove(session, why, evicted=True)
        return len(expired)

    def total_bytes(self) -> int:
        with self._lock:
            return sum(s.nbytes() for s in self._sessions.values())

    def _check_memory(self) -> None:
        # Caller holds self._lock.
        if self.max_bytes is None:
            return
        largest = max((s.nbytes() for s in self._sessions.values()), default=0)
        self.session_bytes = max(self.session_bytes, largest)
        if (len(self._sessions) + 1) * self.session_bytes > self.max_bytes:
            raise PolicyError(
                Code.RESOURCE_EXHAUSTED,
                f"session memory is full: {len(self._sessions)} sessions of about {self.session_bytes:,} "
                f"bytes each, budget {self.max_bytes:,} bytes; retry later",
            )

    def _expiry(self, session: Session, now: float) -> str | None:
        if now - session.last_used > self.ttl_s:
            return f"expired after {self.ttl_s:g} s idle"
        if now - session.created > self.max_age_s:
            return f"expired at the {self.max_age_s:g} s age cap"
        return None

    def _remove(self, session: Session, why: str, evicted: bool = False) -> None:
        # Caller holds self._lock. The record is dropped; a request already holding the session's
        # lock finishes on its own copy and sees `closed` before it stores anything.
        self._sessions.pop(session.id, None)
        if self._named.get((session.owner, session.request_id)) is session:
            del self._named[(session.owner, session.request_id)]
        session.closed = True
        session.state, session.last_reply = None, None
        self.evictions += evicted
        log.info("session %s", why, extra={"session": session.id, "chunk": session.chunk_id})
        self._gone[session.id] = why
        while len(self._gone) > _TOMBSTONES:
            self._gone.popitem(last=False)
