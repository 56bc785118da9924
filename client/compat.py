"""Before moving: does the server's model fit this robot? Every mismatch is listed, not just the first."""

from __future__ import annotations

from tacforcing.client.api import Code, PolicyError, ServerInfo
from tacforcing.client.protocol import PROTOCOL_VERSION
from tacforcing.client.robots.base import RobotSpec


def mismatches(info: ServerInfo, spec: RobotSpec, image_encoding: str = "raw") -> list[str]:
    problems = []
    if info.protocol_version != PROTOCOL_VERSION:
        problems.append(f"protocol {info.protocol_version!r}, this client speaks {PROTOCOL_VERSION!r}")
    if dict(info.cameras) != dict(spec.cameras):
        problems.append(f"cameras {info.cameras} != robot's {spec.cameras}")
    if tuple(info.proprio_shape) != tuple(spec.proprio_shape):
        problems.append(f"proprio {list(info.proprio_shape)} != robot's {list(spec.proprio_shape)}")
    uses_tactile = info.tactile_on_start or info.tactile_on_push
    if uses_tactile and tuple(info.tactile_shape) != tuple(spec.tactile_shape):
        problems.append(f"tactile {list(info.tactile_shape)} != robot's {list(spec.tactile_shape)}")
    if info.action_dim != spec.action_dim:
        problems.append(f"action_dim {info.action_dim} != robot's {spec.action_dim}")
    if abs(info.control_hz - spec.control_hz) > 1e-6:
        problems.append(f"control_hz {info.control_hz:g} != robot's {spec.control_hz:g}")
    if info.num_blocks < 1 or info.block_size < 1 or info.horizon != info.num_blocks * info.block_size:
        problems.append(f"inconsistent chunk: H={info.horizon} K={info.num_blocks} B={info.block_size}")
    if image_encoding not in info.image_encodings:
        problems.append(
            f"image encoding {image_encoding!r} not served (server offers {list(info.image_encodings)})"
        )
    return problems


def check_compatible(info: ServerInfo, spec: RobotSpec, image_encoding: str = "raw") -> None:
    """Raise :class:`PolicyError` (code ``INCOMPATIBLE``) naming every mismatch."""
    problems = mismatches(info, spec, image_encoding)
    if problems:
        raise PolicyError(
            Code.INCOMPATIBLE, f"model {info.model_id!r} does not fit this robot: " + "; ".join(problems)
        )
