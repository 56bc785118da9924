"""The transport registry: wire-format name -> a function that opens a :class:`PolicyTransport`.

The one list of transport names: ``connect``, the ``run`` and ``eval`` command lines, the evaluator
and the server app (which names its listeners by these keys) all read it. Transport modules load
lazily, so importing this registry costs nothing.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from tacforcing.client.api import PolicyTransport

TOKEN_ENV = "TACFORCING_TOKEN"


def _path(help: str) -> Any:
    return field(default=None, metadata={"help": help, "exists": True, "kind": "file"})


@dataclass(frozen=True)
class Security:
    """Credentials for any transport; each uses the fields it understands (token: both)."""

    token: str | None = field(default=None, metadata={"help": f"bearer token (or env {TOKEN_ENV})"})
    tls_ca: Path | None = _path("gRPC over TLS, trusting this CA certificate")
    tls_cert: Path | None = _path("client certificate (mutual TLS)")
    tls_key: Path | None = _path("client key (mutual TLS)")
    curve_server_cert: Path | None = _path("ZeroMQ CURVE: the server's public certificate")
    curve_client_cert: Path | None = _path("ZeroMQ CURVE: this client's secret certificate")

    def with_env_token(self) -> Security:
        """This, with the token from ``TACFORCING_TOKEN`` when none was given."""
        return self if self.token else replace(self, token=os.environ.get(TOKEN_ENV) or None)


def _grpc(address: str, sec: Security) -> PolicyTransport:
    from tacforcing.client.grpc_transport import GrpcSecurity, GrpcTransport

    return GrpcTransport(address, GrpcSecurity(sec.token, sec.tls_ca, sec.tls_cert, sec.tls_key))


def _zmq(address: str, sec: Security) -> PolicyTransport:
    from tacforcing.client.zmq_transport import ZmqSecurity, ZmqTransport

    return ZmqTransport(address, ZmqSecurity(sec.token, sec.curve_server_cert, sec.curve_client_cert))


TRANSPORTS: dict[str, Callable[[str, Security], PolicyTransport]] = {"grpc": _grpc, "zmq": _zmq}
DEFAULT_TRANSPORT = "grpc"


def open_transport(name: str, address: str, security: Security | None = None) -> PolicyTransport:
    """A transport of kind ``name`` (a key of :data:`TRANSPORTS`) to ``address``; nothing is sent yet."""
    if name not in TRANSPORTS:
        raise ValueError(f"unknown transport {name!r} (one of {', '.join(TRANSPORTS)})")
    return TRANSPORTS[name](address, security or Security())
