"""``serve --random-init``: an untrained model shaped like our own simulated robot, so ``tacforcing
run`` drives it out of the box (observation sizes, limits and instructions from the simulator's spec;
network sizes from ``--size``)."""

from __future__ import annotations

import numpy as np

from tacforcing.server.model import (
    ModelConfig,
    TacForcingPolicy,
    instruction_limit,
    random_policy,
    tiny_config,
)
from tacforcing.server.model.normalization import NormStats


def sim_robot_config(size: str = "default", mode: str | None = None) -> ModelConfig:
    """``tiny`` or ``default`` networks over the simulator's cameras, proprio, actions and touch, with
    an instruction limit that holds every task's instruction whole."""
    from tacforcing.sim.registry import task_classes  # light: task modules import numpy only
    from tacforcing.sim.spec import SPEC

    networks = tiny_config() if size == "tiny" else ModelConfig()
    shape = networks.replace(
        action_dim=SPEC.action_dim,
        proprio_dim=SPEC.proprio_dim,
        cameras=SPEC.cameras,
        image_size=(SPEC.image_size, SPEC.image_size),
        num_fingertips=SPEC.tactile_shape[0],
        tactile_channels=SPEC.tactile_shape[1],
        tactile_size=SPEC.tactile_shape[2:],
        control_hz=float(SPEC.control_hz),
        max_instruction_bytes=instruction_limit(c.instruction for c in task_classes().values()),
    )
    return shape.replace(mode=mode) if mode else shape


def sim_robot_norm(config: ModelConfig) -> NormStats:
    """Map an untrained model's O(1) outputs to small moves near the robot's home pose, clipped to its
    limits: the client's safety check then lets the blocks through instead of holding the robot."""
    from tacforcing.sim.spec import ACTION_HIGH, ACTION_LOW

    span = ACTION_HIGH - ACTION_LOW
    mean = np.clip(0.0, ACTION_LOW + 0.2 * span, ACTION_HIGH - 0.2 * span).astype(np.float32)
    return NormStats(
        mean,
        (span / 100).astype(np.float32),
        np.zeros(config.proprio_dim, np.float32),
        np.ones(config.proprio_dim, np.float32),
        action_min=ACTION_LOW.astype(np.float32),
        action_max=ACTION_HIGH.astype(np.float32),
    )


def sim_robot_policy(size: str, mode: str | None, device: str, seed: int = 0) -> TacForcingPolicy:
    config = sim_robot_config(size, mode)
    model = random_policy(config, seed=seed).model
    return TacForcingPolicy(model, sim_robot_norm(config), device, model_id=f"random-{config.mode}-{seed}")
