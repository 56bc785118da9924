"""DART demonstrations: the simulator executes the expert's command plus zero-mean noise, the dataset
records the expert's clean command.

A learned policy reproduces the expert only up to an error, so at test time it visits states the
expert's own demonstrations never show, and it has never seen the expert recover from them.
Executing noisy commands puts the demonstrations in those states, with the expert's label there
(Laskey et al., 2017, "DART: Noise Injection for Robust Imitation Learning"). The noise is Gaussian,
i.i.d. per control step, per channel group in millimetres: the finger closures (grip) and the
wrist positions (arm); rotations are left alone (the experts never rotate the wrists).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tacforcing.sim.spec import ACTION_NAMES

GRIP_CHANNELS = tuple(i for i, n in enumerate(ACTION_NAMES) if n.endswith(("_thumb", "_index")))
ARM_CHANNELS = tuple(i for i, n in enumerate(ACTION_NAMES) if n.endswith(("_x", "_y", "_z")))
NOISE_STREAM = 0x44415254  # mixed into the episode seed: the noise never draws from the physics' stream


@dataclass(frozen=True)
class ExecutionNoise:
    """Standard deviations in millimetres; zero everywhere is no noise."""

    grip_mm: float = 0.0
    arm_mm: float = 0.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")

    @property
    def active(self) -> bool:
        return self.grip_mm > 0 or self.arm_mm > 0

    def record(self) -> dict[str, float]:
        """What the manifest says about this noise."""
        return {"grip_mm": float(self.grip_mm), "arm_mm": float(self.arm_mm)}

    def generator(self, episode_seed: int) -> np.random.Generator:
        """One episode's noise stream: reproducible from its seed, independent of the physics'."""
        return np.random.default_rng([episode_seed, NOISE_STREAM])

    def apply(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of ``action``; the input is left as it is (it stays the expert's label)."""
        noisy = np.array(action, dtype=np.float32, copy=True)
        if self.grip_mm > 0:
            noisy[list(GRIP_CHANNELS)] += rng.normal(0.0, self.grip_mm * 1e-3, len(GRIP_CHANNELS))
        if self.arm_mm > 0:
            noisy[list(ARM_CHANNELS)] += rng.normal(0.0, self.arm_mm * 1e-3, len(ARM_CHANNELS))
        return noisy


class NoisyExecution:
    """An environment that executes every command plus ``noise``; everything else is the wrapped
    environment's. Build the expert on the wrapped environment (its privileged state is the same)."""

    def __init__(self, env: Any, noise: ExecutionNoise) -> None:
        self.env, self.noise = env, noise
        self.rng = noise.generator(0)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is None:
            raise ValueError("a noisy episode needs a seed: its noise stream is drawn from it")
        self.rng = self.noise.generator(seed)
        return self.env.reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        return self.env.step(self.noise.apply(action, self.rng))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)


def check_resume_noise(manifest: dict[str, Any], noise: ExecutionNoise | None) -> None:
    """Refuse to add episodes of one noise to a folder recorded with another (clean = no noise)."""
    wanted = noise.record() if noise is not None and noise.active else None
    if manifest["episodes"] and manifest.get("execution_noise") != wanted:
        raise ValueError(
            f"this folder was recorded with execution noise {manifest.get('execution_noise')}, "
            f"not {wanted}: record into another folder"
        )
