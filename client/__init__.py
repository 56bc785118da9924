"""TacForcing robot client: numpy, grpcio, protobuf, pyzmq and msgpack only.

Never imports torch, mujoco, rerun or the server/simulator packages at import time; the names
below load their module on first use (so ``import tacforcing.client`` stays instant).

    from tacforcing.client import connect, run_episode, LoopOptions
    from tacforcing.sim.robot import SimRobot
    robot = SimRobot("lift_can", image_size=64); robot.reset(seed=0)
    client = connect("127.0.0.1:50051", "grpc")
    stats = run_episode(robot, client, LoopOptions(seed=0))
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "PolicyTransport": "api",
    "ServerInfo": "api",
    "Block": "api",
    "Timing": "api",
    "StartRequest": "api",
    "PolicyError": "api",
    "PolicyClient": "policy_client",
    "ClientOptions": "policy_client",
    "connect": "connection",
    "ControlLoop": "loop",
    "LoopOptions": "loop",
    "run_episode": "loop",
    "EpisodeStats": "stats",
    "SafetyLimits": "safety",
    "check_block": "safety",
    "Robot": "robots.base",
    "RobotSpec": "robots.base",
    "Observation": "robots.base",
    "RobotStatus": "robots.base",
    "GrpcTransport": "grpc_transport",
    "ZmqTransport": "zmq_transport",
}
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"tacforcing.client.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'tacforcing.client' has no attribute {name!r}")
