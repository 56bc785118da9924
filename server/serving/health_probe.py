"""`tacforcing-health`: exit 0 when the local server's gRPC health service says SERVING.

The container HEALTHCHECK and other probes run it. Its defaults come from the environment the
server runs in, so one set of variables configures both (flags override them):
``TACFORCING_GRPC_PORT`` (default 50051), ``TACFORCING_HEALTH_HOST`` (default 127.0.0.1),
``TACFORCING_TLS_CA`` (set = TLS, trusting this CA; for a self-signed server, its certificate),
``TACFORCING_TLS_SERVER_NAME`` (the name the certificate was issued for, when not the host),
``TACFORCING_TLS_CLIENT_CERT`` / ``TACFORCING_TLS_CLIENT_KEY`` (mutual TLS).
No token is needed: the health service is open. NOT_SERVING (draining) exits 1, like no answer.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

PORT_ENV = "TACFORCING_GRPC_PORT"


def _env(name: str, default: str | None = None, help: str = "") -> str | None:
    return field(
        default_factory=lambda: os.environ.get(name) or default, metadata={"help": f"{help} (env {name})"}
    )  # type: ignore[return-value]


def _env_path(name: str, help: str) -> Path | None:
    return field(  # type: ignore[return-value]
        default_factory=lambda: Path(v) if (v := os.environ.get(name)) else None,
        metadata={"help": f"{help} (env {name})"},
    )


@dataclass(frozen=True)
class ProbeOptions:
    host: str = _env("TACFORCING_HEALTH_HOST", "127.0.0.1", "server address to probe")  # type: ignore[assignment]
    port: int = field(
        default_factory=lambda: int(os.environ.get(PORT_ENV) or 50051),
        metadata={"help": f"the server's gRPC port (env {PORT_ENV})"},
    )
    tls_ca: Path | None = _env_path(
        "TACFORCING_TLS_CA", "TLS: trust this CA (or the server's own certificate)"
    )
    tls_server_name: str | None = _env("TACFORCING_TLS_SERVER_NAME", None, "TLS: name on the certificate")
    tls_cert: Path | None = _env_path("TACFORCING_TLS_CLIENT_CERT", "mutual TLS: client certificate")
    tls_key: Path | None = _env_path("TACFORCING_TLS_CLIENT_KEY", "mutual TLS: client key")
    service: str = field(default="", metadata={"help": 'health service name ("" = the whole server)'})
    timeout_s: float = field(default=4.0, metadata={"flag": "timeout", "help": "seconds to wait"})


def probe(opt: ProbeOptions) -> str:
    """The health status name (``SERVING``, ``NOT_SERVING``, …), or ``UNREACHABLE: why``."""
    import grpc
    from grpc_health.v1 import health_pb2, health_pb2_grpc

    address = f"{opt.host}:{opt.port}"
    if opt.tls_ca or opt.tls_cert:
        read = lambda p: p.read_bytes() if p else None  # noqa: E731
        creds = grpc.ssl_channel_credentials(read(opt.tls_ca), read(opt.tls_key), read(opt.tls_cert))
        names = [("grpc.ssl_target_name_override", opt.tls_server_name)] if opt.tls_server_name else []
        channel = grpc.secure_channel(address, creds, options=names)
    else:
        channel = grpc.insecure_channel(address)
    with channel:
        stub = health_pb2_grpc.HealthStub(channel)
        try:
            reply = stub.Check(health_pb2.HealthCheckRequest(service=opt.service), timeout=opt.timeout_s)
        except grpc.RpcError as exc:
            return f"UNREACHABLE: {exc.code() if hasattr(exc, 'code') else exc}"
    return health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status)


def main(argv: Sequence[str] | None = None) -> int:
    from tacforcing.client.options import add_options, options_from

    parser = argparse.ArgumentParser(prog="tacforcing-health", description=__doc__.split("\n")[0])
    add_options(parser, ProbeOptions)
    status = probe(options_from(parser.parse_args(argv), ProbeOptions))
    print(status)
    return 0 if status == "SERVING" else 1


if __name__ == "__main__":
    sys.exit(main())
