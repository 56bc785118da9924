"""Options of the serving process, written once (the ``serve`` command line is derived from them).

Light: plain dataclasses, importable by the CLI without grpc servers, zmq sockets or torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.client.protocol import MAX_MESSAGE_BYTES


@dataclass(frozen=True)
class GrpcOptions:
    host: str = "127.0.0.1"
    port: int = 50051  # 0 = any free port
    # Each in-flight unary call, and each open Stream (one per robot using it), holds a thread.
    max_workers: int = 96
    max_message_bytes: int = MAX_MESSAGE_BYTES
    keepalive_s: float = 20.0
    stream: bool = True  # offer the bidirectional Stream method (False: unary only, like older servers)
    reflection: bool = True
    token: str | None = None
    tls_cert: Path | None = None
    tls_key: Path | None = None
    tls_client_ca: Path | None = None  # set = mutual TLS (clients must present a cert it signed)


@dataclass(frozen=True)
class ZmqOptions:
    host: str = "127.0.0.1"
    port: int = 5555  # 0 = any free port
    max_workers: int = 64
    max_message_bytes: int = MAX_MESSAGE_BYTES
    heartbeat_s: float = 5.0
    token: str | None = None
    curve_secret_key: Path | None = None  # a zmq certificate file holding the server's secret key
    curve_clients_dir: Path | None = None  # allow-list: one public-key certificate file per client


@dataclass(frozen=True)
class AppOptions:
    # One field per listener, named like the client's TRANSPORTS keys (None = that listener off).
    grpc: GrpcOptions | None = GrpcOptions()
    zmq: ZmqOptions | None = ZmqOptions()
    max_sessions: int = field(default=64, metadata={"help": "open sessions at most (more are refused)"})
    session_ttl_s: float = field(
        default=60.0, metadata={"flag": "session-ttl", "help": "idle seconds before a session is evicted"}
    )
    max_session_age_s: float = field(
        default=3600.0, metadata={"flag": "max-session-age", "help": "seconds before any session is evicted"}
    )
    batching: bool = field(
        default=True, metadata={"help": "batch pushes of different sessions (--no-batching: one at a time)"}
    )
    max_batch: int = field(default=32, metadata={"help": "largest cross-session batch"})
    # Longest wait of a model call for requests already received (decoding, validating); never for
    # idle sessions (flag: --max-wait-ms).
    max_wait_s: float = 0.002
    max_message_bytes: int = MAX_MESSAGE_BYTES  # (flag: --max-message-mb)
    drain_s: float = field(
        default=2.0,
        metadata={"flag": "drain-seconds", "help": "seconds new sessions are refused before stopping"},
    )
    grace_s: float = field(default=10.0, metadata={"help": "seconds in-flight calls may finish at stop"})
