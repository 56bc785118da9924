"""The fleet benchmark drives the real realtime control loop: its blocks, stalls and round trips."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.robots.base import Robot
from tacforcing.client.safety import SafetyLimits, check_block
from tacforcing.server.benchmarks.serving import fleet
from tacforcing.server.benchmarks.serving.procs import start_server

ROBOTS, SECONDS = 2, 1.0


@pytest.fixture(scope="module")
def server():
    child = start_server("tiny", batching=True)  # its own process, as in `bench serve`
    yield child
    child.close()


def test_two_robots_play_their_blocks_without_faults(server):
    info = fleet._server_info(server.hello["zmq"], "zmq")
    r = fleet.fleet_stall(server.hello["zmq"], "zmq", ROBOTS, SECONDS)
    # every tick is one of B actions of a block, unless held: about robots x 30 Hz / B blocks
    per_robot = SECONDS * info.control_hz / info.block_size
    assert r["expected_blocks"] == ROBOTS * int(np.ceil(per_robot))
    assert 0.5 * r["expected_blocks"] <= r["blocks"] <= r["expected_blocks"] + ROBOTS
    assert r["faults"] == r["rejected"] == r["aborted"] == 0 and not r["errors"] and r["clean"]
    assert 0 <= r["stall_p50_ms"] <= r["stall_p99_ms"] <= r["stall_max_ms"]
    assert 0 <= r["late_blocks"] <= r["blocks"]
    # the reply has a whole tick before it is late: the stall never exceeds the round trip
    assert r["rtt_p50_ms"] >= r["stall_p50_ms"] and r["rtt_p99_ms"] >= r["stall_p99_ms"]
    assert r["rtt_p50_ms"] > 0 and r["rtt_p99_ms"] >= r["server_p99_ms"] > 0  # the server's part


def test_repeats_report_each_run(server):
    r = fleet.repeated_fleet(server.hello["grpc"], "grpc", ROBOTS, 0.5, repeats=2)
    assert r["repeats"] == len(r["runs"]) == 2
    assert r["blocks"] == sum(run["blocks"] for run in r["runs"])
    assert r["stall_max_ms"] == max(run["stall_max_ms"] for run in r["runs"])
    assert r["clean"] and r["faults"] == 0


def test_the_synthetic_robot_fits_the_served_model(server):
    info = fleet._server_info(server.hello["zmq"], "zmq")
    spec = fleet.robot_spec(info)
    obs, tactile = fleet.fake_inputs(info)
    robot = fleet.SyntheticRobot(spec, obs, tactile)
    assert isinstance(robot, Robot)
    assert {k: img.shape for k, img in obs.images.items()} == dict(spec.cameras)
    assert tactile.shape == spec.tactile_shape and spec.control_hz == 30
    np.testing.assert_array_equal(robot.last_target(), np.zeros(spec.action_dim))
    action = np.full(spec.action_dim, 3.0, np.float32)
    robot.apply(action)
    robot.hold()
    np.testing.assert_array_equal(robot.last_target(), action)
    assert not robot.status().done
    # an untrained model's large, jumpy actions pass the safety check
    jumpy = np.array([[50.0] * spec.action_dim, [-50.0] * spec.action_dim] * info.block_size)
    verdict = check_block(
        jumpy[: info.block_size], robot.last_target(), SafetyLimits.from_spec(spec), info.block_size
    )
    assert verdict.ok
