"""Unit checks of the client pieces that need no server: safety verdicts, compatibility, retries."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.api import Block, PolicyError
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.robots.hardware_template import HardwareRobot, template_spec
from tacforcing.client.safety import SafetyLimits, check_block

LIMITS = SafetyLimits(np.full(2, -1.0, np.float32), np.full(2, 1.0, np.float32), np.full(2, 0.5, np.float32))


@pytest.mark.parametrize(
    "actions, reason",
    [
        (np.zeros((3, 2), np.float32), ""),
        (np.zeros((2, 2), np.float32), "shape"),
        (np.zeros((3, 2), np.int32), "shape"),
        (np.array([[0, 0], [0, np.inf], [0, 0]], np.float32), "non_finite"),
        (np.array([[0, 0], [0, 0], [0, -1.5]], np.float32), "out_of_limits"),
        (
            np.array([[0.6, 0], [0.6, 0], [0.6, 0]], np.float32),
            "step_too_large",
        ),  # first action vs current target
    ],
)
def test_check_block(actions, reason):
    verdict = check_block(actions, np.zeros(2, np.float32), LIMITS, block_size=3)
    assert verdict.ok == (reason == "") and verdict.reason == reason


class FlakyTransport:
    """UNAVAILABLE ``failures`` times, then a block echoing the sequence it was sent."""

    def __init__(self, failures: int) -> None:
        self.failures, self.sequences = failures, []

    def server_info(self, timeout_s):
        raise AssertionError("not used")

    def start_chunk(self, request, timeout_s):
        self.sequences.append(request.sequence)
        if len(self.sequences) <= self.failures:
            raise PolicyError("UNAVAILABLE", "down")
        return Block("s", request.sequence, 1, 1, 0, np.zeros((1, 1), np.float32), False, 0)

    def close(self):
        pass


def test_retries_reuse_the_sequence_number_then_give_up():
    from tacforcing.client.robots.base import Observation

    transport = FlakyTransport(failures=2)
    client = PolicyClient(lambda: transport, ClientOptions(retries=3, backoff_s=0.001))
    client.info = type(
        "Info", (), {"tactile_on_start": False, "max_instruction_bytes": 64, "block_size": 1, "action_dim": 1}
    )()
    obs = Observation({}, np.zeros(1, np.float32), "go")
    assert client.start_chunk(obs, None).sequence == 1 and transport.sequences == [1, 1, 1]
    assert client.retries == 2
    transport.failures = 99
    with pytest.raises(PolicyError) as err:
        client.start_chunk(obs, None)
    assert err.value.code == "UNAVAILABLE" and transport.sequences[3:] == [2, 2, 2, 2]


def test_hardware_template_is_a_skeleton():
    robot = HardwareRobot(template_spec())
    with pytest.raises(NotImplementedError):
        robot.observe()
    with pytest.raises(NotImplementedError):
        robot.hold()


def test_transport_registry_names_the_server_listeners_and_the_app_options():
    import dataclasses

    from tacforcing.client.transports import TRANSPORTS
    from tacforcing.server.serving.options import AppOptions

    assert list(TRANSPORTS) == ["grpc", "zmq"]
    assert set(TRANSPORTS) <= {f.name for f in dataclasses.fields(AppOptions)}


def test_server_listeners_come_from_the_transport_registry(app):
    from tacforcing.client.transports import TRANSPORTS
    from tacforcing.server.serving.listeners import TRANSPORT_LISTENERS

    assert list(TRANSPORT_LISTENERS) == list(TRANSPORTS)
    assert list(app.listeners) == list(TRANSPORTS)  # the fixture serves every transport
    assert all(app.address(name) == app.listeners[name].address for name in TRANSPORTS)


def test_options_helper_derives_flags_from_the_dataclass():
    import argparse

    from tacforcing.client.options import add_options, options_from
    from tacforcing.server.model.config import ModelConfig
    from tacforcing.server.training.options import TrainOptions

    parser = argparse.ArgumentParser()
    add_options(parser, TrainOptions)
    opts = options_from(
        parser.parse_args(
            [
                "--data",
                "d",
                "--out",
                "o",
                "--mode",
                "base",
                "--num-blocks",
                "4",
                "--block-size",
                "3",
                "--steps-per-block",
                "5",
            ]
        ),
        TrainOptions,
    )
    assert (opts.mode, opts.num_blocks, opts.block_size, opts.steps_per_block) == ("base", 4, 3, 5)
    defaults = options_from(parser.parse_args(["--data", "d", "--out", "o"]), TrainOptions)
    model = ModelConfig()
    assert (defaults.num_blocks, defaults.block_size, defaults.steps_per_block, defaults.window) == (
        model.num_blocks,
        model.block_size,
        model.steps_per_block,
        model.window,
    )
