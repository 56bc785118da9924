"""End to end with a pretrained-style VLM in the context slot: a tiny random SmolVLM/Idefics3 saved to
disk is trained on (frozen, feature cache), served from the checkpoint plus ``--context-path``, and
drives simulated episodes over gRPC and ZeroMQ; streamed chunks equal the offline reference."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from tacforcing.client import LoopOptions, PolicyError, connect, run_episode
from tacforcing.client.cli import build_parser
from tacforcing.client.options import options_from
from tacforcing.client.transports import TRANSPORTS
from tacforcing.server.model.policy import TacForcingPolicy
from tacforcing.server.serving.app import ServingApp
from tacforcing.server.serving.options import ModelSource, ServeOptions
from tacforcing.server.serving.serve_main import load_policy
from tacforcing.server.training.random_demos import write_random_demos
from tacforcing.server.training.trainer import Trainer, TrainOptions
from tests.client.conftest import IMAGE, B, K, address, app_options, safe_norm
from tests.client.helpers import RecordingRobot
from tests.serving.helpers import Wire, episode_inputs, reference_chunk, stream_chunk

pytest.importorskip("transformers")
FOLDER = "smolvlm-local"  # where "the user" keeps the base weights on the serving machine


@pytest.fixture(scope="module")
def vlm_checkpoint(tmp_path_factory, tiny_vlm):
    root = tmp_path_factory.mktemp("vlm-run")
    data = write_random_demos(root / "demos", episodes=2, length=20, image_size=IMAGE)
    opts = TrainOptions(
        data=data,
        out=str(root / "run"),
        context_encoder=f"hf:{tiny_vlm}",
        feature_cache=str(root / "features"),
        steps=2,
        batch_size=4,
        warmup=1,
        val_every=2,
        num_blocks=K,
        block_size=B,
        steps_per_block=1,
        start_stride=B,
    )
    return Trainer(opts).run()


@pytest.fixture(scope="module")
def vlm_policy(vlm_checkpoint, tiny_vlm, tmp_path_factory) -> TacForcingPolicy:
    moved = shutil.copytree(tiny_vlm, tmp_path_factory.mktemp("elsewhere") / FOLDER)
    args = build_parser().parse_args(
        ["serve", "--checkpoint", str(vlm_checkpoint), "--context-path", str(moved)]
    )
    served = load_policy(options_from(args, ModelSource), options_from(args, ServeOptions))
    assert served.config.context_path == str(moved)  # the flag overrides the path in the checkpoint
    # Random demonstrations taught it random jumps the robot's step limit refuses: serve its outputs
    # near home, as the other client tests do with untrained models.
    return TacForcingPolicy(served.model, safe_norm(served.config), "cpu", served.model_id)


@pytest.fixture
def vlm_app(vlm_policy):
    apps: list[ServingApp] = []

    def make(**options) -> ServingApp:
        apps.append(ServingApp(vlm_policy, dataclasses.replace(app_options(), **options)))
        return apps[-1]

    yield make
    for app in apps:
        app.drain()


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_vlm_episode_over_transport(vlm_app, sim_robot, transport):
    app = vlm_app()
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    stats = run_episode(
        robot, connect(address(app, transport), transport), LoopOptions(max_steps=2 * K * B + 3)
    )
    assert stats.steps == 2 * K * B + 3 and robot.kinds() == "a" * stats.steps
    assert stats.chunks_started == 3 and stats.blocks_received == 2 * K + 1
    assert not stats.faults and not stats.rejected and stats.aborted is None
    assert len(app.store) == 0


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_vlm_streaming_equals_offline_reference(vlm_app, vlm_policy, transport):
    wire = Wire(transport, vlm_app().address(transport))
    info = wire.info()
    assert info.context_encoder == f"hf:{FOLDER}"
    obs, frames = episode_inputs(vlm_policy.config, seed=5)
    blocks = stream_chunk(wire, obs, frames, seed=77)
    streamed = np.concatenate([b.actions for b in blocks])
    np.testing.assert_allclose(streamed, reference_chunk(vlm_policy, obs, frames, 77), atol=1e-5, rtol=1e-5)
    wire.close()


def test_vlm_sessions_are_refused_before_memory_runs_out(vlm_app, vlm_policy):
    per_session = vlm_policy.session_bytes()
    assert per_session > vlm_policy.model.context_encoder.num_tokens * vlm_policy.config.d_model
    app = vlm_app(session_memory_mb=1.5 * per_session / (1 << 20))  # room for one session, not two
    obs, frames = episode_inputs(vlm_policy.config, seed=1)
    wires = {t: Wire(t, app.address(t)) for t in TRANSPORTS}
    first = wires["grpc"].start(obs, frames[0], 1)
    for wire in wires.values():
        with pytest.raises(PolicyError) as err:
            wire.start(obs, frames[0], 1)
        assert err.value.code == "RESOURCE_EXHAUSTED" and "memory" in err.value.message
    wires["grpc"].end(first.session_id)
    assert wires["zmq"].start(obs, frames[0], 1).block_index == 1  # the memory came back
    for wire in wires.values():
        wire.close()
