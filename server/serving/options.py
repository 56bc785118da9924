"""Options of the serving process, written once (the ``serve`` command line is derived from them).

Light: plain dataclasses, importable by the CLI without grpc servers, zmq sockets or torch.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.client.protocol import MAX_MESSAGE_BYTES
from tacforcing.client.transports import TOKEN_ENV
from tacforcing.server.fields import device_field

MODEL_SIZES = ("tiny", "default")  # tiny_config() or ModelConfig(); the last is the default
BIND_HOST = "127.0.0.1"  # every listener binds loopback unless told otherwise
# gRPC: each in-flight unary call, and each open Stream (one per robot), holds a thread. ZeroMQ
# needs none: one thread serves every request (server/serving/zmq_service.py).
MAX_WORKERS = 96


def prefer_passive_openmp() -> None:
    """Idle OpenMP threads sleep at once instead of spinning (unless OMP_WAIT_POLICY is set): a
    server's large calls run on several torch threads (``--parallel-from``), and between them a
    spinning worker takes a core from the listeners and the robots' replies. Call it before torch
    is imported: OpenMP reads the variable once, when it loads."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


@dataclass(frozen=True)
class GrpcOptions:
    host: str = BIND_HOST
    port: int = 50051  # 0 = any free port
    max_workers: int = MAX_WORKERS
    max_message_bytes: int = MAX_MESSAGE_BYTES
    keepalive_s: float = 20.0
    stream: bool = True  # offer the bidirectional Stream method (False: unary only)
    reflection: bool = True
    token: str | None = None
    tokens: tuple[tuple[str, str], ...] = ()  # (principal, token) pairs, beside ``token``
    tls_cert: Path | None = None
    tls_key: Path | None = None
    tls_client_ca: Path | None = None  # set = mutual TLS (clients must present a cert it signed)


@dataclass(frozen=True)
class ZmqOptions:
    host: str = BIND_HOST
    port: int = 5555  # 0 = any free port
    max_message_bytes: int = MAX_MESSAGE_BYTES
    heartbeat_s: float = 5.0
    token: str | None = None
    tokens: tuple[tuple[str, str], ...] = ()  # (principal, token) pairs, beside ``token``
    curve_secret_key: Path | None = None  # a zmq certificate file holding the server's secret key
    curve_clients_dir: Path | None = None  # allow-list: one public-key certificate file per client


@dataclass(frozen=True)
class OpenpiOptions:
    """openpi's websocket protocol (``openpi_client.WebsocketClientPolicy``): one connection, one session."""

    host: str = BIND_HOST
    port: int = 8000  # openpi's usual port; 0 = any free port
    max_message_bytes: int = MAX_MESSAGE_BYTES
    token: str | None = None  # accepted as openpi's "Authorization: Api-Key T" or "Bearer T"


@dataclass(frozen=True)
class MetricsOptions:
    """The Prometheus ``/metrics`` endpoint (plain HTTP, no token: bind it where only scrapers reach)."""

    host: str = BIND_HOST
    port: int = 9464  # 0 = any free port


@dataclass(frozen=True)
class RerunOptions:
    """The server-side Rerun recording of every session (``--rerun-save`` / ``--rerun-connect``)."""

    save: Path | None = None  # an .rrd file
    connect: str | None = None  # a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy
    queue_size: int = 1024  # events waiting for the recording thread; more are dropped (counted)


LOG_FORMATS = ("text", "json")
_PORT = {"min": -1, "max": 65535}  # a listener's port: 0 = any free, -1 = off


@dataclass(frozen=True)
class AppOptions:
    # One field per listener, named like the client's TRANSPORTS keys (None = that listener off).
    grpc: GrpcOptions | None = GrpcOptions()
    zmq: ZmqOptions | None = ZmqOptions()
    openpi: OpenpiOptions | None = None  # a foreign protocol: off unless asked for (--openpi-port)
    metrics: MetricsOptions | None = None  # None = no /metrics endpoint
    rerun: RerunOptions | None = None  # None = no Rerun recording
    max_sessions: int = field(
        default=64, metadata={"min": 1, "help": "open sessions at most (more are refused)"}
    )
    session_memory_mb: float = field(
        default=0.0,
        metadata={
            "help": "MiB all sessions' retained state may take (0 = half the device's free memory at start)"
        },
    )
    session_ttl_s: float = field(
        default=60.0,
        metadata={"flag": "session-ttl", "above": 0, "help": "idle seconds before a session is evicted"},
    )
    max_session_age_s: float = field(
        default=3600.0,
        metadata={"flag": "max-session-age", "above": 0, "help": "seconds before any session is evicted"},
    )
    batching: bool = field(
        default=True, metadata={"help": "batch pushes of different sessions (--no-batching: one at a time)"}
    )
    max_batch: int = field(default=32, metadata={"min": 1, "help": "largest cross-session batch"})
    # A lone session's small matrices run slower split over threads (server/serving/threads.py).
    parallel_from: int = field(
        default=8,
        metadata={
            "help": "model calls over fewer sessions than this run on one torch thread, larger ones "
            "on all of --torch-threads (0: every call on all)"
        },
    )
    # Longest wait of a model call for requests already received (decoding, validating); never for
    # idle sessions (flag: --max-wait-ms).
    max_wait_s: float = 0.002
    max_message_bytes: int = MAX_MESSAGE_BYTES  # (flag: --max-message-mb)
    drain_s: float = field(
        default=2.0,
        metadata={"flag": "drain-seconds", "help": "seconds new sessions are refused before stopping"},
    )
    grace_s: float = field(default=10.0, metadata={"help": "seconds in-flight calls may finish at stop"})
    batch_invariant: bool = field(
        default=True,
        metadata={"help": "a block's numbers do not depend on its batch (off: plain batched GEMMs)"},
    )
    replica_id: str = field(
        default="",
        metadata={"help": "this server's name in ServerInfo.replica_id (default: host name + random suffix)"},
    )
    allow_unauthenticated: str = field(
        default="",
        metadata={"help": "comma list of transports that may stay open while another requires credentials"},
    )


def _path(help: str, exists: bool = True) -> Path | None:
    return field(default=None, metadata={"help": help, "exists": exists})  # type: ignore[return-value]


@dataclass(frozen=True)
class ModelSource:
    """What ``serve`` serves: a checkpoint, or an untrained model (one or the other)."""

    checkpoint: Path | None = _path(
        "checkpoint folder (model.safetensors + config.json + ...); default: the shipped demo one",
        exists=False,  # checked by the loader, which also names a run folder's checkpoint
    )
    random_init: bool = field(
        default=False,
        metadata={"help": "serve an untrained model shaped like the simulated robot (tests, benchmarks)"},
    )


@dataclass(frozen=True)
class ServeOptions:
    """``serve``'s own flags; they fill :class:`GrpcOptions` and :class:`ZmqOptions` (defaults from there)."""

    size: str = field(
        default=MODEL_SIZES[-1], metadata={"choices": MODEL_SIZES, "help": "model size for --random-init"}
    )
    mode: str | None = field(
        default=None, metadata={"help": "ablation mode for --random-init (default: the config's)"}
    )
    device: str = device_field()
    context_path: Path | None = _path(
        "local folder of the base VLM weights (hf context encoder): overrides the checkpoint's config"
    )
    continuity_actions: int | None = field(
        default=None,
        metadata={
            "help": "pull each chunk's first C actions toward the robot's last commanded action "
            "instead of the checkpoint's C (0 = off)"
        },
    )
    host: str = field(
        default=GrpcOptions.host, metadata={"help": "address to bind (0.0.0.0 for every interface)"}
    )
    grpc_port: int = field(
        default=GrpcOptions.port, metadata={**_PORT, "help": "gRPC port (0 = any free; -1 = off)"}
    )
    zmq_port: int = field(
        default=ZmqOptions.port, metadata={**_PORT, "help": "ZeroMQ port (0 = any free; -1 = off)"}
    )
    openpi_port: int = field(
        default=-1,
        metadata={
            **_PORT,
            "help": "also speak openpi's websocket protocol on this port (0 = any free; -1 = off)",
        },
    )
    max_message_mb: float = field(
        default=AppOptions.max_message_bytes / (1 << 20),
        metadata={"above": 0, "help": "largest message, MiB"},
    )
    max_wait_ms: float = field(
        default=AppOptions.max_wait_s * 1e3, metadata={"help": "longest wait to fill a batch"}
    )
    token: str | None = field(
        default=GrpcOptions.token, metadata={"help": f"require this bearer token (or env {TOKEN_ENV})"}
    )
    token_file: Path | None = _path("'principal token' pairs, one a line: one principal per robot")
    tls_cert: Path | None = _path("gRPC TLS certificate")
    tls_key: Path | None = _path("gRPC TLS key")
    tls_client_ca: Path | None = _path("require client certificates signed by this CA (mTLS)")
    zmq_curve_key: Path | None = _path("server CURVE secret-key certificate file")
    zmq_curve_clients: Path | None = _path("folder of allowed client CURVE public-key files")
    reflection: bool = field(default=GrpcOptions.reflection, metadata={"help": "gRPC server reflection"})
    torch_threads: int = field(default=0, metadata={"help": "torch intra-op threads (0 = torch's default)"})
    metrics_port: int = field(
        default=-1,
        metadata={
            **_PORT,
            "help": "serve Prometheus /metrics on this port, on --host (0 = any free; -1 = off)",
        },
    )
    rerun_save: Path | None = _path(
        "record every session to this Rerun .rrd file (off by default; needs the viz extra)", exists=False
    )
    rerun_connect: str | None = field(
        default=None,
        metadata={
            "help": "stream every session to a running Rerun viewer at this URL (e.g. "
            "rerun+http://127.0.0.1:9876/proxy)"
        },
    )
    log_level: str = "INFO"
    log_format: str = field(
        default=LOG_FORMATS[0],
        metadata={"choices": LOG_FORMATS, "help": "json: one JSON object a line, with session/chunk/block"},
    )
