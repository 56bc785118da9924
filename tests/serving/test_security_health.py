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

from tacforcing.server.serving.bench.clients import GrpcClient, WireError, ZmqClient
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.serving.conftest import connect
from tests.serving.helpers import episode_inputs

TOKEN = "s3cret-token"


@pytest.mark.parametrize("transport", ["grpc", "zmq"])
def test_missing_or_wrong_token_is_refused(make_app, policy, transport):
    app = make_app(token=TOKEN)
    obs, frames = episode_inputs(policy.config, 0)
    for token in (None, "wrong"):
        with pytest.raises(WireError) as err:
            connect(app, transport, token=token).start(obs, frames[0], 1, seed=0)
        assert err.value.code == "UNAUTHENTICATED"
    assert connect(app, transport, token=TOKEN).start(obs, frames[0], 1, seed=0).block_index == 1


def _health(address: str, channel: grpc.Channel | None = None) -> int:
    stub = health_pb2_grpc.HealthStub(channel or grpc.insecure_channel(address))
    return stub.Check(health_pb2.HealthCheckRequest(service="tacforcing.v1.PolicyService"), timeout=5).status


def test_health_is_open_without_token_and_turns_not_serving_on_drain(make_app, policy):
    app = make_app(token=TOKEN, drain_s=1.5)
    assert _health(app.grpc.address) == health_pb2.HealthCheckResponse.SERVING
    client = GrpcClient(app.grpc.address, token=TOKEN)
    obs, frames = episode_inputs(policy.config, 0)
    live = client.start(obs, frames[0], 1, seed=0)
    drain = threading.Thread(target=app.drain)
    drain.start()
    time.sleep(0.3)
    assert _health(app.grpc.address) == health_pb2.HealthCheckResponse.NOT_SERVING
    with pytest.raises(WireError) as err:
        client.start(obs, frames[0], 1, seed=0)  # new sessions go elsewhere
    assert err.value.code == "UNAVAILABLE"
    assert client.push(live.session_id, 2, 1, frames[1]).block_index == 2  # live ones finish their chunk
    drain.join(timeout=15)
    with pytest.raises(WireError):
        GrpcClient(app.grpc.address, timeout_s=1).info()


def _openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_mutual_tls(make_app, tmp_path):
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "1",
             "-subj", "/CN=test-ca", cwd=tmp_path)
    for name in ("server", "client"):
        _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key", "-out", f"{name}.csr",
                 "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1", cwd=tmp_path)
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
                 "-out", f"{name}.pem", "-days", "1", "-copy_extensions", "copy", cwd=tmp_path)
    app = make_app(grpc=GrpcOptions(port=0, tls_cert=tmp_path / "server.pem", tls_key=tmp_path / "server.key",
                                    tls_client_ca=tmp_path / "ca.pem"), zmq=None)
    ca = (tmp_path / "ca.pem").read_bytes()
    good = grpc.ssl_channel_credentials(ca, (tmp_path / "client.key").read_bytes(),
                                        (tmp_path / "client.pem").read_bytes())
    assert GrpcClient("", channel=grpc.secure_channel(app.grpc.address, good)).info().num_blocks > 0
    anonymous = grpc.secure_channel(app.grpc.address, grpc.ssl_channel_credentials(ca))
    with pytest.raises(WireError):
        GrpcClient("", channel=anonymous, timeout_s=3).info()


def test_curve_allow_list(make_app, tmp_path):
    server_dir, allowed, other = (tmp_path / d for d in ("server", "allowed", "other"))
    for d in (server_dir, allowed, other):
        d.mkdir()
    _, server_secret = zmq.auth.create_certificates(server_dir, "server")
    zmq.auth.create_certificates(allowed, "robot")
    zmq.auth.create_certificates(other, "intruder")
    app = make_app(grpc=None, zmq=ZmqOptions(port=0, curve_secret_key=server_secret, curve_clients_dir=allowed))
    server_public, _ = zmq.auth.load_certificate(server_secret)

    def client(folder, name) -> ZmqClient:
        c = ZmqClient(app.zmq.address, timeout_s=1.5, context=zmq.Context())
        c.sock.disconnect(app.zmq.address)
        c.sock.curve_publickey, c.sock.curve_secretkey = zmq.auth.load_certificate(folder / f"{name}.key_secret")
        c.sock.curve_serverkey = server_public
        c.sock.connect(app.zmq.address)
        return c

    assert client(allowed, "robot").info()["ok"]
    with pytest.raises(WireError):  # the handshake is refused: no reply at all
        client(other, "intruder").info()
