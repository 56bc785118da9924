"""Build a :class:`PolicyClient` for an address and a transport name (a key of ``TRANSPORTS``)."""

from __future__ import annotations

from tacforcing.client.errors import UsageError
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.transports import DEFAULT_TRANSPORT, TRANSPORTS, Security, open_transport


def check_address(address: str) -> str:
    """``address`` when it is ``host:port`` (``tcp://`` allowed), else a one-line UsageError: a
    bare host would dial a default port (443 for gRPC) that no policy server listens on."""
    host, sep, port = address.removeprefix("tcp://").rpartition(":")
    if not (sep and host.strip("[]") and port.isdigit() and 0 < int(port) < 65536):
        raise UsageError(
            f"--server {address!r}: give HOST:PORT, e.g. 127.0.0.1:50051 (gRPC) or 127.0.0.1:5555 (ZeroMQ)"
        )
    return address


def connect(
    address: str,
    transport: str = DEFAULT_TRANSPORT,
    *,
    security: Security | None = None,
    options: ClientOptions | None = None,
) -> PolicyClient:
    """``address`` is ``host:port`` (gRPC) or ``host:port`` / ``tcp://host:port`` (ZeroMQ).

    Nothing is sent yet: call :meth:`PolicyClient.check` with the robot's spec before moving.
    """
    if transport not in TRANSPORTS:
        raise ValueError(f"unknown transport {transport!r} (one of {', '.join(TRANSPORTS)})")
    return PolicyClient(lambda: open_transport(transport, address, security), options)
