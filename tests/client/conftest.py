"""Fixtures: a random-init policy shaped like the simulator, served in-process on port 0."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from tacforcing.server.model import ModelConfig, random_policy, tiny_config
from tacforcing.server.model.normalization import NormStats
from tacforcing.server.model.policy import TacForcingPolicy
from tacforcing.server.serving.app import AppOptions, ServingApp
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.random_init import sim_robot_norm
from tacforcing.server.serving.zmq_service import ZmqOptions
from tacforcing.sim import SPEC

torch.set_num_threads(1)
IMAGE = 32
K, B = 4, 5


def sim_config() -> ModelConfig:
    """The simulator's shapes with tiny networks (K=4 blocks of B=5 so an episode spans several chunks)."""
    return tiny_config(
        num_blocks=K,
        block_size=B,
        steps_per_block=1,
        action_dim=SPEC.action_dim,
        proprio_dim=SPEC.proprio_dim,
        cameras=SPEC.cameras,
        image_size=(IMAGE, IMAGE),
        num_fingertips=SPEC.tactile_shape[0],
        tactile_channels=SPEC.tactile_shape[1],
        tactile_size=SPEC.tactile_shape[2:],
        max_instruction_bytes=128,
        control_hz=float(SPEC.control_hz),
    )


def safe_norm(config: ModelConfig) -> NormStats:
    """Un-normalise an untrained model's O(1) outputs to small moves near home, inside the limits
    (``serve --random-init``'s, without its clipping: the tests see what the model asks for)."""
    return dataclasses.replace(sim_robot_norm(config), action_min=None, action_max=None)


@pytest.fixture(scope="session")
def sim_policy() -> TacForcingPolicy:
    cfg = sim_config()
    return TacForcingPolicy(
        random_policy(cfg, seed=0).model, safe_norm(cfg), "cpu", model_id="random-sim-test"
    )


def app_options(grpc_port: int = 0, zmq_port: int = 0) -> AppOptions:
    return AppOptions(
        grpc=GrpcOptions(port=grpc_port, max_workers=8, reflection=False),
        zmq=ZmqOptions(port=zmq_port),
        drain_s=0.0,
        grace_s=1.0,
        max_wait_s=0.0,
    )


@pytest.fixture
def make_app(sim_policy):
    apps: list[ServingApp] = []

    def make(**options) -> ServingApp:
        app = ServingApp(sim_policy, dataclasses.replace(app_options(), **options))
        apps.append(app)
        return app

    yield make
    for app in apps:
        app.drain()


@pytest.fixture
def app(make_app) -> ServingApp:
    return make_app()


def address(app: ServingApp, transport: str) -> str:
    return app.address(transport)


@pytest.fixture(scope="module")
def sim_robot():
    from tacforcing.sim.robot import SimRobot

    robot = SimRobot(
        "lift_can", image_size=IMAGE, max_step_fraction=0.25
    )  # tight, so the tests can exceed it
    yield robot
    robot.close()
