"""Sessions belong to the principal that opened them (tokens, token file, mTLS subject, CURVE key);
another principal can neither push to, start a chunk on, nor end them, over either transport."""

from __future__ import annotations

import pytest
import zmq
import zmq.auth

from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.messages import StartChunk
from tacforcing.client.transports import TRANSPORTS
from tacforcing.client.zmq_transport import ZmqSecurity, ZmqTransport
from tacforcing.server.serving.auth import TokenTable, bearer, tokens
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.serving.conftest import connect
from tests.serving.helpers import episode_inputs

PAIRS = (("robot-a", "token-a"), ("robot-b", "token-b"))


@pytest.fixture
def two_robot_app(make_app):
    return make_app(
        grpc=GrpcOptions(port=0, tokens=PAIRS, max_workers=16, max_message_bytes=1 << 20),
        zmq=ZmqOptions(port=0, tokens=PAIRS, max_message_bytes=1 << 20),
    )


def _code(call) -> str:
    with pytest.raises(PolicyError) as err:
        call()
    return err.value.code.value


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_another_principal_cannot_touch_a_session(two_robot_app, policy, transport):
    a = connect(two_robot_app, transport, token="token-a")
    b = connect(two_robot_app, transport, token="token-b")
    obs, frames = episode_inputs(policy.config, 0)
    opened = a.start(obs, frames[0], 1, seed=5)
    sid = opened.session_id
    assert _code(lambda: b.push(sid, 2, 1, frames[1])) == "PERMISSION_DENIED"
    assert _code(lambda: b.start(obs, frames[0], 2, session_id=sid, seed=1)) == "PERMISSION_DENIED"
    assert _code(lambda: b.end(sid)) == "PERMISSION_DENIED"
    # nothing of A's session changed: its next push is fresh (not a replay of B's), at block 2
    nxt = a.push(sid, 2, 1, frames[1])
    assert (nxt.block_index, nxt.replayed) == (2, False)
    assert a.end(sid) > 0


def test_a_token_file_names_principals(tmp_path):
    path = tmp_path / "tokens"
    path.write_text("# robots\nrobot-a token-a\n\nrobot-b  token-b  # the second arm\n")
    assert tokens("single", path) == (("token", "single"), ("robot-a", "token-a"), ("robot-b", "token-b"))
    table = TokenTable(tokens(None, path))
    assert (table.principal("token-b"), table.principal("nope"), table.principal(None)) == (
        "robot-b",
        None,
        None,
    )
    path.write_text("robot-a\n")
    with pytest.raises(ValueError):
        tokens(None, path)
    with pytest.raises(ValueError):
        TokenTable((("a", "same"), ("b", "same")))


def test_the_bearer_scheme_is_case_insensitive():
    # Defect 8 of the audit: RFC 6750 makes the scheme case-insensitive; "bearer" was refused.
    for scheme in ("Bearer", "bearer", "BEARER"):
        assert bearer((("authorization", f"{scheme} t0k"),)) == "t0k"
    assert bearer((("authorization", "Basic t0k"),)) is None


def test_lowercase_bearer_is_accepted_over_grpc(make_app, policy):
    app = make_app(token="t0k")
    transport = GrpcTransport(app.address("grpc"))
    transport._metadata = (("authorization", "bearer t0k"),)
    assert transport.server_info(10.0).num_blocks == policy.config.num_blocks


def test_without_auth_everyone_is_one_principal(app, policy):
    # Unchanged behaviour without auth: whoever knows a session id may drive it.
    a, b = connect(app, "grpc"), connect(app, "zmq")
    obs, frames = episode_inputs(policy.config, 0)
    sid = a.start(obs, frames[0], 1, seed=5).session_id
    assert b.push(sid, 2, 1, frames[1]).block_index == 2


def test_curve_without_grpc_auth_refuses_to_start(make_app, tmp_path):
    # Defect 8 of the audit: with CURVE on, the same server's gRPC port stayed open and plaintext.
    _, server_secret = zmq.auth.create_certificates(str(tmp_path), "server")
    clients = tmp_path / "clients"
    clients.mkdir()
    zmq_opts = ZmqOptions(port=0, curve_secret_key=server_secret, curve_clients_dir=clients)
    with pytest.raises(ValueError, match="grpc"):
        make_app(zmq=zmq_opts)
    app = make_app(zmq=zmq_opts, allow_unauthenticated="grpc")  # said explicitly: allowed
    assert app.listeners["zmq"].authenticates and not app.listeners["grpc"].authenticates


def test_request_ids_over_the_limit_are_refused(app, policy):
    obs, frames = episode_inputs(policy.config, 0)
    request = StartChunk("", 1, obs["images"], obs["proprio"], "", frames[0], 0, "r" * 65)
    for transport in TRANSPORTS:
        with pytest.raises(PolicyError) as err:
            connect(app, transport).transport.start_chunk(request, 10.0)
        assert err.value.code == "INVALID_ARGUMENT"


def test_curve_keys_are_principals(make_app, policy, tmp_path, zmq_context):
    server_dir, allowed = tmp_path / "server", tmp_path / "allowed"
    server_dir.mkdir(), allowed.mkdir()
    _, server_secret = zmq.auth.create_certificates(server_dir, "server")
    for name in ("a", "b"):
        zmq.auth.create_certificates(allowed, name)
    app = make_app(
        grpc=None, zmq=ZmqOptions(port=0, curve_secret_key=server_secret, curve_clients_dir=allowed)
    )

    def robot(name: str) -> ZmqTransport:
        sec = ZmqSecurity(
            curve_server_cert=server_dir / "server.key", curve_client_cert=allowed / f"{name}.key_secret"
        )
        return ZmqTransport(app.address("zmq"), sec, context=zmq_context)

    obs, frames = episode_inputs(policy.config, 0)
    a, b = robot("a"), robot("b")
    opened = a.start_chunk(StartChunk("", 1, obs["images"], obs["proprio"], "", frames[0], 3), 10.0)
    with pytest.raises(PolicyError) as err:
        b.push_tactile(opened.session_id, 2, 1, frames[1], 10.0)
    assert err.value.code == "PERMISSION_DENIED"
    assert a.push_tactile(opened.session_id, 2, 1, frames[1], 10.0).block_index == 2
