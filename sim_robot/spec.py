"""The simulator's fixed contract: names, shapes, rates and action limits (no MuJoCo import here)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HANDS = ("lh", "rh")
CAMERAS = ("top", "left_wrist", "right_wrist")
# MuJoCo camera name for each observation key.
CAMERA_MJCF = {"top": "top", "left_wrist": "lh_wrist", "right_wrist": "rh_wrist"}
FINGERTIPS = ("lh_thumb", "lh_index", "rh_thumb", "rh_index")
# Per fingertip: normal force, shear x/y (N per taxel), slip x/y (m/s); sim_robot/tactile.py says how.
TACTILE_CHANNELS = ("normal_n", "shear_x_n", "shear_y_n", "slip_x_mps", "slip_y_mps")
TACTILE_RES = 16
TACTILE_PITCH = 1.25e-3  # m: 16 taxels cover the 20 mm pad edge to edge
CONTROL_HZ = 30
PHYSICS_HZ = 600
BLOCK = 5  # B: actions per block; experts react only at block boundaries.
HORIZON = 50  # H: actions per chunk.
# Bumped whenever the tasks or their physics change: results and demonstrations of another version
# do not compare with this one's (the dataset format carries it, evaluation records name it).
SIMULATOR_VERSION = 4
IMAGE_SIZE = 64  # default camera size (pixels, square)

# Per hand, in this order: wrist x, y, z displacement from the hand's home pose (m, world axes),
# wrist roll, pitch, yaw (rad), thumb closure, index closure (m, 0 = open).
HAND_ACTION_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "thumb", "index")
WRIST_NAMES = HAND_ACTION_NAMES[:6]  # proprio reads these at the flange (see Physics.proprio)
_HAND_LOW = np.array([-0.25, -0.2, -0.3, -0.8, -0.8, -0.8, 0.0, 0.0], dtype=np.float32)
_HAND_HIGH = np.array([0.25, 0.2, 0.1, 0.8, 0.8, 0.8, 0.07, 0.07], dtype=np.float32)
ACTION_LOW = np.concatenate([_HAND_LOW, _HAND_LOW])
ACTION_HIGH = np.concatenate([_HAND_HIGH, _HAND_HIGH])
ACTION_NAMES = tuple(f"{h}_{n}" for h in HANDS for n in HAND_ACTION_NAMES)
# Proprio: per hand the 8 joint positions (same layout as the action), then their 8 velocities.
PROPRIO_NAMES = tuple(f"{h}_{n}_{kind}" for h in HANDS for kind in ("pos", "vel") for n in HAND_ACTION_NAMES)
# Where each action dimension's measured joint position sits in proprio.
POSITION_IN_PROPRIO = tuple(PROPRIO_NAMES.index(f"{a}_pos") for a in ACTION_NAMES)


@dataclass(frozen=True)
class SimSpec:
    """Everything a model config needs to know about the simulator's observations and actions."""

    cameras: tuple[str, ...] = CAMERAS
    image_size: int = IMAGE_SIZE
    proprio_dim: int = len(PROPRIO_NAMES)
    action_dim: int = len(ACTION_NAMES)
    tactile_shape: tuple[int, int, int, int] = (
        len(FINGERTIPS),
        len(TACTILE_CHANNELS),
        TACTILE_RES,
        TACTILE_RES,
    )
    fingertips: tuple[str, ...] = FINGERTIPS
    tactile_channels: tuple[str, ...] = TACTILE_CHANNELS
    control_hz: int = CONTROL_HZ
    physics_hz: int = PHYSICS_HZ
    block: int = BLOCK
    horizon: int = HORIZON
    action_names: tuple[str, ...] = ACTION_NAMES
    proprio_names: tuple[str, ...] = PROPRIO_NAMES
    position_in_proprio: tuple[int, ...] = POSITION_IN_PROPRIO
    action_low: tuple[float, ...] = field(default_factory=lambda: tuple(float(x) for x in ACTION_LOW))
    action_high: tuple[float, ...] = field(default_factory=lambda: tuple(float(x) for x in ACTION_HIGH))


SPEC = SimSpec()


def sim_spec(image_size: int = IMAGE_SIZE) -> SimSpec:
    """The spec for a given image size (everything else is fixed)."""
    return SimSpec(image_size=image_size)
