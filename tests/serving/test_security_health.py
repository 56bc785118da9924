"""Token auth on both transports, TLS, CURVE allow-list, and the health service across a drain."""

from __future__ import annotations

import shutil
import subprocess
import threading
import time

import grpc
import pytest
import zmq
import zmq.auth
from grpc_health.v1 import health_pb2, health_pb2_grpc

from tacforcing.client.grpc_transport import GrpcSecurity, GrpcTransport
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.transports import TRANSPORTS
from tacforcing.client.zmq_transport import ZmqSecurity, ZmqTransport
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.serving.conftest import connect
from tests.serving.helpers import episode_inputs

TOKEN = "s3cret-token"


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_missing_or_wrong_token_is_refused(make_app, policy, transport):
    app = make_app(token=TOKEN)
    obs, frames = episode_inputs(policy.config, 0)
    for token in (None, "wrong"):
        with pytest.raises(PolicyError) as err:
            connect(app, transport, token=token).start(obs, frames[0], 1, seed=0)
        assert err.value.code == "UNAUTHENTICATED"
    assert connect(app, transport, token=TOKEN).start(obs, frames[0], 1, seed=0).block_index == 1


def _health(address: str, channel: grpc.Channel | None = None) -> int:
    stub = health_pb2_grpc.HealthStub(channel or grpc.insecure_channel(address))
    return stub.Check(health_pb2.HealthCheckRequest(service="tacforcing.v1.PolicyService"), timeout=5).status


def test_health_is_open_without_token_and_turns_not_serving_on_drain(make_app, policy):
    app = make_app(token=TOKEN, drain_s=1.5)
    assert _health(app.listeners["grpc"].address) == health_pb2.HealthCheckResponse.SERVING
    client = connect(app, "grpc", token=TOKEN)
    obs, frames = episode_inputs(policy.config, 0)
    live = client.start(obs, frames[0], 1, seed=0)
    drain = threading.Thread(target=app.drain)
    drain.start()
    time.sleep(0.3)
    assert _health(app.listeners["grpc"].address) == health_pb2.HealthCheckResponse.NOT_SERVING
    with pytest.raises(PolicyError) as err:
        client.start(obs, frames[0], 1, seed=0)  # new sessions go elsewhere
    assert err.value.code == "UNAVAILABLE"
    assert client.push(live.session_id, 2, 1, frames[1]).block_index == 2  # live ones finish their chunk
    drain.join(timeout=15)
    with pytest.raises(PolicyError):
        GrpcTransport(app.listeners["grpc"].address).server_info(1.0)


def _openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_mutual_tls(make_app, tmp_path):
    _openssl(
        "req",
        "-x509",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "ca.key",
        "-out",
        "ca.pem",
        "-days",
        "1",
        "-subj",
        "/CN=test-ca",
        cwd=tmp_path,
    )
    for name in ("server", "client"):
        _openssl(
            "req",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-keyout",
            f"{name}.key",
            "-out",
            f"{name}.csr",
            "-subj",
            "/CN=localhost",
            "-addext",
            "subjectAltName=DNS:localhost,IP:127.0.0.1",
            cwd=tmp_path,
        )
        _openssl(
            "x509",
            "-req",
            "-in",
            f"{name}.csr",
            "-CA",
            "ca.pem",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-out",
            f"{name}.pem",
            "-days",
            "1",
            "-copy_extensions",
            "copy",
            cwd=tmp_path,
        )
    app = make_app(
        grpc=GrpcOptions(
            port=0,
            tls_cert=tmp_path / "server.pem",
            tls_key=tmp_path / "server.key",
            tls_client_ca=tmp_path / "ca.pem",
        ),
        zmq=None,
    )
    good = GrpcSecurity(
        tls_ca=tmp_path / "ca.pem", tls_cert=tmp_path / "client.pem", tls_key=tmp_path / "client.key"
    )
    assert GrpcTransport(app.listeners["grpc"].address, good).server_info(10.0).num_blocks > 0
    anonymous = GrpcSecurity(tls_ca=tmp_path / "ca.pem")
    with pytest.raises(PolicyError):
        GrpcTransport(app.listeners["grpc"].address, anonymous).server_info(3.0)


def test_curve_allow_list(make_app, tmp_path, zmq_context):
    server_dir, allowed, other = (tmp_path / d for d in ("server", "allowed", "other"))
    for d in (server_dir, allowed, other):
        d.mkdir()
    _, server_secret = zmq.auth.create_certificates(server_dir, "server")
    zmq.auth.create_certificates(allowed, "robot")
    zmq.auth.create_certificates(other, "intruder")
    app = make_app(
        grpc=None, zmq=ZmqOptions(port=0, curve_secret_key=server_secret, curve_clients_dir=allowed)
    )

    def client(folder, name) -> ZmqTransport:
        sec = ZmqSecurity(
            curve_server_cert=server_dir / "server.key", curve_client_cert=folder / f"{name}.key_secret"
        )
        return ZmqTransport(app.listeners["zmq"].address, sec, context=zmq_context)

    assert client(allowed, "robot").server_info(10.0).protocol_version == "tacforcing.v1"
    with pytest.raises(PolicyError) as err:  # the handshake is refused: no reply at all
        client(other, "intruder").server_info(1.5)
    assert err.value.code == "DEADLINE_EXCEEDED"
