"""The task interface: what a task adds on top of `Physics` (reset variation, success, instruction)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # task modules stay import-light (no MuJoCo) so the registry can list them
    from tacforcing.sim.physics import Physics


@dataclass
class Outcome:
    """The task's verdict after a control step. `failure` names the cause ("dropped", "crushed" ...)."""

    success: bool = False
    failure: str | None = None

    @property
    def done(self) -> bool:
        return self.success or self.failure is not None


@dataclass
class Task:
    """Base class: subclasses set `name`, `scene`, `instruction`, `max_steps` and override the hooks."""

    name: str = ""
    scene: str = ""
    instruction: str = ""
    max_steps: int = 150
    hidden: dict[str, float] = field(default_factory=dict)

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        """Sample the hidden (and visible) variation and write it into the model and state."""
        raise NotImplementedError

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        """Called after every control step."""
        raise NotImplementedError

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        """State only the scripted expert may use."""
        return {}


def pinch_force(physics: Physics, hand: str, object_geoms: set[int]) -> float:
    """Largest per-finger normal force (N) between one hand's two pads and an object."""
    return max(
        physics.contact_force(physics.geom_ids(f"{hand}_{f}_pad", f"{hand}_{f}_link"), object_geoms)
        for f in ("thumb", "index")
    )
