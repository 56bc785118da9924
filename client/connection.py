"""Build a :class:`PolicyClient` for an address and a transport name (a key of ``TRANSPORTS``)."""

from __future__ import annotations

from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.transports import DEFAULT_TRANSPORT, TRANSPORTS, Security, open_transport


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
