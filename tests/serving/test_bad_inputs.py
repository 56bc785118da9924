"""Bad requests each get their documented code, with no traceback, while a healthy session streams on."""

from __future__ import annotations

import threading

import grpc
import numpy as np
import pytest

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.tensors import to_proto
from tacforcing.client.transports import TRANSPORTS
from tests.serving import raw
from tests.serving.conftest import connect
from tests.serving.helpers import episode_inputs, reference_chunk, stream_chunk

MAX_BYTES = 64 << 10


def _live(client, cfg, finish: bool = False):
    obs, frames = episode_inputs(cfg, seed=21)
    start = client.start(obs, frames[0], 10, seed=1)
    if finish:
        return stream_chunk(client, obs, frames, seed=1, session_id=start.session_id, first_sequence=11)[-1]
    return start


def _tactile(cfg, **change):
    shape = change.pop("shape", (cfg.num_fingertips, cfg.tactile_channels, *cfg.tactile_size))
    t = np.full(shape, 1e-4, dtype=change.pop("dtype", np.float32))
    return t


def _nan(cfg):
    t = _tactile(cfg)
    t[0, 0, 0, 0] = np.nan
    return t


CASES = {  # name -> (request maker (client, cfg) -> None, expected code)
    "wrong_shape": (
        lambda c, cfg: c.push(_live(c, cfg).session_id, 11, 1, _tactile(cfg, shape=(1, 2, 3))),
        "INVALID_ARGUMENT",
    ),
    "wrong_dtype": (
        lambda c, cfg: c.push(_live(c, cfg).session_id, 11, 1, _tactile(cfg, dtype=np.float64)),
        "INVALID_ARGUMENT",
    ),
    "nan": (lambda c, cfg: c.push(_live(c, cfg).session_id, 11, 1, _nan(cfg)), "INVALID_ARGUMENT"),
    "missing_tactile": (lambda c, cfg: c.push(_live(c, cfg).session_id, 11, 1, None), "INVALID_ARGUMENT"),
    "sequence_zero": (
        lambda c, cfg: c.push(_live(c, cfg).session_id, 0, 1, _tactile(cfg)),
        "INVALID_ARGUMENT",
    ),
    "oversize": (
        lambda c, cfg: c.push("x", 1, 1, np.zeros(MAX_BYTES // 4 + 1024, np.float32)),
        "RESOURCE_EXHAUSTED",
    ),
    "unknown_session": (lambda c, cfg: c.push("no-such-session", 1, 1, _tactile(cfg)), "NOT_FOUND"),
    "stale_sequence": (
        lambda c, cfg: c.push(_live(c, cfg).session_id, 9, 1, _tactile(cfg)),
        "FAILED_PRECONDITION",
    ),
    "wrong_chunk": (
        lambda c, cfg: c.push(_live(c, cfg).session_id, 11, 7, _tactile(cfg)),
        "FAILED_PRECONDITION",
    ),
    "after_last_block": (
        lambda c, cfg: (
            (b := _live(c, cfg, finish=True)) and c.push(b.session_id, b.sequence + 1, 1, _tactile(cfg))
        ),
        "FAILED_PRECONDITION",
    ),
    "missing_camera": (
        lambda c, cfg: c.start({**episode_inputs(cfg, 1)[0], "images": {}}, _tactile(cfg), 1),
        "INVALID_ARGUMENT",
    ),
    "long_instruction": (
        lambda c, cfg: c.start({**episode_inputs(cfg, 1)[0], "instruction": "x" * 999}, _tactile(cfg), 1),
        "INVALID_ARGUMENT",
    ),
}


class Healthy(threading.Thread):
    """A session that streams chunks the whole time; its blocks must equal the reference."""

    def __init__(self, app, policy) -> None:
        super().__init__(daemon=True)
        self.client, self.policy, self.stop, self.error = (
            connect(app, "grpc"),
            policy,
            threading.Event(),
            None,
        )
        self.chunks: list[tuple[int, list]] = []

    def run(self) -> None:
        try:
            obs, frames = episode_inputs(self.policy.config, seed=77)
            session, seq = "", 1
            while not self.stop.is_set() or not self.chunks:
                blocks = stream_chunk(
                    self.client, obs, frames, seed=len(self.chunks), session_id=session, first_sequence=seq
                )
                session, seq = blocks[0].session_id, blocks[-1].sequence + 1
                self.chunks.append((len(self.chunks), blocks))
            self.obs, self.frames = obs, frames
        except Exception as exc:  # reported by the test
            self.error = exc

    def check(self) -> None:
        assert self.error is None, self.error
        for seed, blocks in self.chunks:
            streamed = np.concatenate([b.actions for b in blocks])
            np.testing.assert_allclose(
                streamed, reference_chunk(self.policy, self.obs, self.frames, seed), atol=1e-5, rtol=1e-5
            )


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_bad_inputs_get_their_codes(make_app, policy, transport):
    app = make_app(max_message_bytes=MAX_BYTES)
    healthy = Healthy(app, policy)
    healthy.start()
    client = connect(app, transport)
    codes = {}
    for name, (make, _) in CASES.items():
        with pytest.raises(PolicyError) as err:
            make(client, policy.config)
        codes[name] = err.value.code
        assert "Traceback" not in err.value.message and 'File "' not in err.value.message
    healthy.stop.set()
    healthy.join(timeout=30)
    assert codes == {name: code for name, (_, code) in CASES.items()}
    healthy.check()
    assert client.info()  # the server is still fine


def test_garbage_bytes_grpc(app):
    channel = grpc.insecure_channel(app.listeners["grpc"].address)
    call = channel.unary_unary("/tacforcing.v1.PolicyService/PushTactile")  # bytes in, bytes out
    with pytest.raises(grpc.RpcError) as err:
        call(b"\xff\xfe garbage \x00\x01", timeout=5)
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT


@pytest.mark.parametrize(
    "payload", [b"\xc1 not msgpack", b"\x93\x01\x02", b"\xc7\x03\x05abc", b"\x81\xa2op\x07"]
)
def test_garbage_bytes_zmq(app, payload):
    reply = raw.zmq_exchange(app.address("zmq"), payload)
    assert reply["ok"] is False and reply["error"]["code"] == "INVALID_ARGUMENT"
    assert connect(app, "zmq").info().protocol_version == "tacforcing.v1"


def test_bad_tensor_encodings_grpc(app, policy):
    cfg = policy.config
    obs, frames = episode_inputs(cfg, 2)

    def start_with(mutate) -> str:
        req = pb.StartChunkRequest(sequence=1, instruction="x")
        for cam, image in obs["images"].items():
            to_proto(image, req.images[cam])
        to_proto(obs["proprio"], req.proprio)
        to_proto(frames[0], req.tactile)
        mutate(req)
        return raw.grpc_start(app.address("grpc"), req)

    cam = cfg.cameras[0]
    assert start_with(lambda r: setattr(r.images[cam], "encoding", pb.ENCODING_JPEG)) == "INVALID_ARGUMENT"
    assert start_with(lambda r: setattr(r.tactile, "data", b"\x00" * 3)) == "INVALID_ARGUMENT"
    assert start_with(lambda r: setattr(r.tactile, "dtype", pb.DTYPE_UNSPECIFIED)) == "INVALID_ARGUMENT"
    assert start_with(lambda r: r.tactile.shape.append(-1)) == "INVALID_ARGUMENT"
