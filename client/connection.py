"""Build a :class:`PolicyClient` for an address and a transport name."""

from __future__ import annotations

from pathlib import Path

from tacforcing.client.policy_client import ClientOptions, PolicyClient


def connect(address: str, transport: str = "grpc", *, token: str | None = None, options: ClientOptions | None = None,
            tls_ca: Path | None = None, tls_cert: Path | None = None, tls_key: Path | None = None,
            curve_server_cert: Path | None = None, curve_client_cert: Path | None = None) -> PolicyClient:
    """``address`` is ``host:port`` (gRPC) or ``host:port`` / ``tcp://host:port`` (ZeroMQ).

    Nothing is sent yet: call :meth:`PolicyClient.check` with the robot's spec before moving.
    """
    if transport == "grpc":
        from tacforcing.client.grpc_transport import GrpcSecurity, GrpcTransport

        sec = GrpcSecurity(token=token, tls_ca=tls_ca, tls_cert=tls_cert, tls_key=tls_key)
        return PolicyClient(lambda: GrpcTransport(address, sec), options)
    if transport == "zmq":
        from tacforcing.client.zmq_transport import ZmqSecurity, ZmqTransport

        zsec = ZmqSecurity(token=token, curve_server_cert=curve_server_cert, curve_client_cert=curve_client_cert)
        return PolicyClient(lambda: ZmqTransport(address, zsec), options)
    raise ValueError(f"unknown transport {transport!r} (grpc or zmq)")
