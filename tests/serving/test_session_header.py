"""The session id in gRPC metadata (x-session-id): taken when the body has none, refused when it
names another session (unary and Stream); a client-chosen open_session_id names the new session
over both transports; each server reports its own replica_id."""

from __future__ import annotations

import grpc
import pytest

from tacforcing.client.policy_client import PolicyClient
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol import proto_codec
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.client.protocol.routing import SESSION_HEADER
from tacforcing.client.robots.base import Observation
from tacforcing.client.transports import TRANSPORTS, open_transport
from tests.serving.helpers import TIMEOUT_S, episode_inputs


def _opening(obs, frames, sequence: int = 1, open_session_id: str = "") -> StartChunk:
    return StartChunk(
        "", sequence, obs["images"], obs["proprio"], "", frames[0], 3, open_session_id=open_session_id
    )


@pytest.fixture
def opened(app, policy):
    """A live session (opened over gRPC), a raw stub to the same server, and the inputs."""
    wire = open_transport("grpc", app.address("grpc"))
    obs, frames = episode_inputs(policy.config, 0)
    block = wire.start_chunk(_opening(obs, frames), TIMEOUT_S)
    channel = grpc.insecure_channel(app.address("grpc"))
    yield block, pb_grpc.PolicyServiceStub(channel), frames
    channel.close()
    wire.close()


def _push(block, frames, session_id: str) -> pb.PushTactileRequest:
    return proto_codec.push_to_proto(PushTactile(session_id, block.sequence + 1, block.chunk_id, frames[1]))


def test_a_header_naming_another_session_is_invalid_argument(app, opened):
    block, stub, frames = opened
    with pytest.raises(grpc.RpcError) as refused:
        stub.PushTactile(
            _push(block, frames, block.session_id), metadata=((SESSION_HEADER, "other"),), timeout=TIMEOUT_S
        )
    assert refused.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert SESSION_HEADER in refused.value.details()
    (session,) = app.store._sessions.values()
    assert session.last_sequence == block.sequence  # nothing changed


def test_the_header_stands_for_an_empty_body_session_id(opened):
    block, stub, frames = opened
    reply = stub.PushTactile(
        _push(block, frames, ""), metadata=((SESSION_HEADER, block.session_id),), timeout=TIMEOUT_S
    )
    assert (reply.session_id, reply.block_index) == (block.session_id, 2)


def test_a_stream_refuses_requests_of_another_session_than_its_header(opened):
    block, stub, frames = opened
    request = pb.StreamRequest(push_tactile=_push(block, frames, block.session_id))
    replies = stub.Stream(iter([request]), metadata=((SESSION_HEADER, "other"),), timeout=TIMEOUT_S)
    (reply,) = list(replies)
    assert reply.error.code == "INVALID_ARGUMENT" and SESSION_HEADER in reply.error.message


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_an_opening_takes_the_client_chosen_id_and_its_retry_replays(app, policy, transport):
    wire = open_transport(transport, app.address(transport))
    try:
        obs, frames = episode_inputs(policy.config, 0)
        first = wire.start_chunk(_opening(obs, frames, 1, "robot-7.a_b"), TIMEOUT_S)
        again = wire.start_chunk(_opening(obs, frames, 1, "robot-7.a_b"), TIMEOUT_S)
        assert first.session_id == again.session_id == "robot-7.a_b" and again.replayed
        later = wire.start_chunk(_opening(obs, frames, 2, "robot-7.a_b"), TIMEOUT_S)
        assert (later.session_id, later.chunk_id) == ("robot-7.a_b", 2) and len(app.store) == 1
        with pytest.raises(PolicyError) as bad:
            wire.start_chunk(_opening(obs, frames, 1, "not a header value"), TIMEOUT_S)
        assert bad.value.code is Code.INVALID_ARGUMENT and "open_session_id" in bad.value.message
    finally:
        wire.close()


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_every_server_reports_its_own_replica_id(make_app, transport):
    named, unnamed = make_app(replica_id="replica-7"), make_app()
    ids = []
    for app in (named, unnamed):
        wire = open_transport(transport, app.address(transport))
        ids.append(wire.server_info(TIMEOUT_S).replica_id)
        wire.close()
    assert ids[0] == "replica-7" and ids[1] and ids[1] != ids[0]


class Recording:
    """A transport that remembers the open_session_id of every StartChunk it sends."""

    def __init__(self, inner) -> None:
        self.inner, self.opened = inner, []

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def start_chunk(self, request, timeout_s):
        self.opened.append(request.open_session_id)
        return self.inner.start_chunk(request, timeout_s)


def test_a_refused_opening_is_retried_under_a_new_id(make_app, policy):
    """A full replica answers RESOURCE_EXHAUSTED; behind a proxy the same id would meet it again."""
    app = make_app(max_sessions=1)
    obs, frames = episode_inputs(policy.config, 0)
    robot_obs = Observation(obs["images"], obs["proprio"], obs["instruction"])
    first = PolicyClient(lambda: open_transport("grpc", app.address("grpc")))
    second = PolicyClient(lambda: Recording(open_transport("grpc", app.address("grpc"))))
    try:
        first.start_chunk(robot_obs, frames[0])
        with pytest.raises(PolicyError) as full:
            second.start_chunk(robot_obs, frames[0])
        assert full.value.code is Code.RESOURCE_EXHAUSTED
        first.end_session()
        block = second.start_chunk(robot_obs, frames[0])
        refused, opened = second.transport.opened
        assert refused != opened == block.session_id
    finally:
        first.close()
        second.close()
