"""The robot side of the loop: what a robot declares (:class:`RobotSpec`) and does (:class:`Robot`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class RobotSpec:
    """Shapes, rate and limits a robot declares; checked against the server's info before moving.

    ``max_step`` bounds the change of each action dimension between consecutive control ticks
    (robot units per tick); the safety check rejects blocks that move faster.
    """

    cameras: dict[str, tuple[int, int, int]]  # name -> (h, w, 3) uint8 RGB
    proprio_shape: tuple[int, ...]
    tactile_shape: tuple[int, ...]  # (M, C, h, w) float32, physical units
    action_dim: int
    control_hz: float
    action_low: np.ndarray
    action_high: np.ndarray
    max_step: np.ndarray
    action_names: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class Observation:
    """What a chunk starts from: camera frames, proprioception and the task instruction."""

    images: dict[str, np.ndarray]
    proprio: np.ndarray
    instruction: str


@dataclass(frozen=True)
class RobotStatus:
    """Episode state. A real robot reports ``done=False`` until its operator or task logic stops it."""

    done: bool = False
    success: bool | None = None
    failure: str | None = None


@runtime_checkable
class Robot(Protocol):
    """A robot driven at ``spec.control_hz``. ``apply`` and ``hold`` each cover one control tick.

    ``hold`` keeps the last commanded target (or the measured position before any command): it never
    extrapolates the last motion. It is what the loop calls whenever no safe action is available.
    """

    spec: RobotSpec

    def observe(self) -> Observation: ...

    def read_tactile(self) -> np.ndarray: ...

    def apply(self, action: np.ndarray) -> None: ...

    def hold(self) -> None: ...

    def status(self) -> RobotStatus: ...

    def last_target(self) -> np.ndarray: ...
