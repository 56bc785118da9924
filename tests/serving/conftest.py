"""Fixtures: a tiny random policy, a serving app on port 0 (both transports), clients of each."""

from __future__ import annotations

import dataclasses

import pytest
import zmq

from tacforcing.client.transports import TRANSPORTS
from tacforcing.server.model import random_policy, tiny_config
from tacforcing.server.serving.app import AppOptions, ServingApp
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.serving.helpers import Wire


@pytest.fixture(scope="session")
def policy():
    return random_policy(tiny_config(), seed=0)


@pytest.fixture
def make_app(policy):
    apps: list[ServingApp] = []

    def make(token: str | None = None, max_message_bytes: int = 1 << 20, **options) -> ServingApp:
        opts = AppOptions(
            grpc=GrpcOptions(port=0, token=token, max_message_bytes=max_message_bytes, max_workers=16),
            zmq=ZmqOptions(port=0, token=token, max_message_bytes=max_message_bytes),
            max_message_bytes=max_message_bytes,
            drain_s=0.0,
            grace_s=2.0,
        )
        app = ServingApp(policy, dataclasses.replace(opts, **options))
        apps.append(app)
        return app

    yield make
    for app in apps:
        app.drain()


@pytest.fixture
def zmq_context():
    """A private ZeroMQ context, destroyed at teardown. Never leave one to the garbage collector: a
    context collected in a cycle with its sockets sees none of them (weak references are cleared
    first), and its term() then blocks forever on the sockets still open in libzmq."""
    ctx = zmq.Context()
    yield ctx
    ctx.destroy(linger=0)


@pytest.fixture
def app(make_app):
    return make_app()


def connect(app: ServingApp, transport: str, token: str | None = None) -> Wire:
    return Wire(transport, app.address(transport), token)


@pytest.fixture(params=list(TRANSPORTS))
def client(request, app):
    c = connect(app, request.param)
    yield c
    c.close()
