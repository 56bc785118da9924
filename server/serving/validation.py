"""Checks every request against the model's config before any model work.

Exact camera set, shapes, dtypes; finite values; instruction size. Raises INVALID_ARGUMENT with a
message that names the field.
"""

from __future__ import annotations

import math
import re

import numpy as np

from tacforcing.client.protocol.errors import invalid
from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.client.protocol.tensors import Jpeg
from tacforcing.server.model import ModelConfig
from tacforcing.server.serving.images import decode_jpeg

MAX_REQUEST_ID_BYTES = 64
# A client-chosen session id travels in an HTTP/2 header too: keep it to header-safe characters.
SESSION_ID_PATTERN = re.compile(r"[A-Za-z0-9._-]{1,64}")


FLOAT32 = np.dtype(np.float32)
UINT8 = np.dtype(np.uint8)
_ZEROS: dict[int, np.ndarray] = {}  # size -> float32 zeros, for all_finite


def all_finite(value: np.ndarray) -> bool:
    """No NaN or infinity in a float array. A large one is dotted with zeros (a finite x times 0
    adds up to 0; an infinity or a NaN makes NaN), cheaper than ``isfinite().all()``, which first
    writes a mask as large as the array (a tactile frame: 5,120 values on every push)."""
    if value.size < 256:
        return bool(np.isfinite(value).all())
    zeros = _ZEROS.get(value.size)
    if zeros is None:
        zeros = _ZEROS.setdefault(value.size, np.zeros(value.size, np.float32))
    return math.isfinite(np.vdot(value, zeros))  # vdot raises no floating-point warning


def check_array(name: str, value: object, dtype: np.dtype, shape: tuple[int, ...]) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise invalid(f"{name}: expected a {np.dtype(dtype).name} tensor of shape {list(shape)}")
    if value.dtype != dtype:
        raise invalid(f"{name}: dtype {value.dtype.name}, expected {np.dtype(dtype).name}")
    if value.shape != shape:
        raise invalid(f"{name}: shape {list(value.shape)}, expected {list(shape)}")
    if value.dtype.kind == "f" and not all_finite(value):
        raise invalid(f"{name}: contains NaN or infinity")
    return value


def tactile_shape(config: ModelConfig) -> tuple[int, ...]:
    return (config.num_fingertips, config.tactile_channels, *config.tactile_size)


def image_shape(config: ModelConfig) -> tuple[int, int, int]:
    return (*config.image_size, 3)


def _tactile(config: ModelConfig, value: np.ndarray | None, required: bool) -> np.ndarray | None:
    if value is None:
        if required:
            raise invalid(f"tactile: required by mode {config.mode!r}")
        return None
    return check_array("tactile", value, FLOAT32, tactile_shape(config))


def _image(config: ModelConfig, name: str, value: object) -> np.ndarray:
    if isinstance(value, Jpeg):
        value = decode_jpeg(value, name)
    return check_array(f"images[{name!r}]", value, UINT8, image_shape(config))


def check_sequence(sequence: int) -> None:
    if sequence < 1:
        raise invalid("sequence: must be >= 1 (and increase with every request of the session)")


def validate_start(config: ModelConfig, req: StartChunk) -> tuple[dict, np.ndarray | None]:
    """The model-ready observation dict and tactile frame of a StartChunk."""
    check_sequence(req.sequence)
    if set(req.images) != set(config.cameras):
        raise invalid(f"images: cameras {sorted(req.images)}, expected exactly {sorted(config.cameras)}")
    images = {cam: _image(config, cam, req.images[cam]) for cam in config.cameras}
    proprio = check_array("proprio", req.proprio, FLOAT32, (config.proprio_dim,))
    if len(req.instruction.encode("utf-8")) > config.max_instruction_bytes:
        raise invalid(f"instruction: longer than {config.max_instruction_bytes} UTF-8 bytes")
    if req.seed is not None and not 0 <= req.seed < 1 << 63:
        raise invalid("seed: must be in [0, 2**63)")
    if len(req.request_id.encode("utf-8")) > MAX_REQUEST_ID_BYTES:
        raise invalid(f"request_id: longer than {MAX_REQUEST_ID_BYTES} UTF-8 bytes")
    if req.open_session_id and not SESSION_ID_PATTERN.fullmatch(req.open_session_id):
        raise invalid("open_session_id: 1-64 characters of [A-Za-z0-9._-]")
    tactile = _tactile(config, req.tactile, required=config.uses_tactile)
    obs = {"images": images, "proprio": proprio, "instruction": req.instruction}
    if req.last_action is not None:
        obs["last_action"] = check_array("last_action", req.last_action, FLOAT32, (config.action_dim,))
    return obs, tactile


def validate_push(config: ModelConfig, req: PushTactile) -> np.ndarray | None:
    check_sequence(req.sequence)
    required = config.tactile_source == "refreshed"
    tactile = _tactile(config, req.tactile, required)
    return tactile if required else None
