"""The task interface: what a task adds on top of `Physics` (reset variation, success, instruction)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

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
    """Base class: subclasses set `name`, `instruction`, `max_steps` (and `scene` where the scene file
    is not named after the task) and override the hooks."""

    name: str = ""
    scene: str = ""
    instruction: str = ""
    max_steps: int = 150
    hidden: dict[str, float] = field(default_factory=dict)
    decisive: ClassVar[str] = ""  # the hidden variable success is studied against (success_by_hidden)

    def __post_init__(self) -> None:
        self.scene = self.scene or self.name

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        """Sample the hidden (and visible) variation and write it into the model and state."""
        raise NotImplementedError

    def before_step(self, physics: Physics, step: int) -> None:
        """Called before control step `step` runs: time-varying loads go here (default: none)."""

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        """Called after every control step."""
        raise NotImplementedError

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        """State only the scripted expert may use."""
        return {}

    def revealed(self, step: int) -> bool:
        """Whether the hidden state shows in the world's contacts at control step `step` (the fill has
        begun, the peg presses on the rim): elsewhere nothing, touch included, can know it (default:
        always)."""
        return True

    def probe_targets(self, step: int) -> dict[str, float]:
        """The hidden state that decides control step `step`, the quantities `leak_probe` asks of what
        a policy observes (default: the constant hidden variables)."""
        return {k: float(v) for k, v in self.hidden.items()}


def pinch_force(physics: Physics, hand: str, object_geoms: set[int]) -> float:
    """Largest per-finger normal force (N) between one hand's two pads and an object."""
    return max(
        physics.contact_force(physics.geom_ids(f"{hand}_{f}_pad", f"{hand}_{f}_link"), object_geoms)
        for f in ("thumb", "index")
    )


class WindowedForce:
    """The mean of the last `window` readings: damage judged on a short-window force, not a spike."""

    def __init__(self, window: int) -> None:
        self.window, self._recent = window, []

    def add(self, force: float) -> float:
        self._recent = (self._recent + [force])[-self.window :]
        return float(np.mean(self._recent))


@dataclass(frozen=True)
class FillSchedule:
    """Mass that flows into an object at a hidden onset: linear over `steps` control steps."""

    mass: float
    onset: int
    steps: int

    @classmethod
    def draw(
        cls,
        rng: np.random.Generator,
        mass_range: tuple[float, float],
        onset_range: tuple[int, int],
        steps: int,
    ) -> FillSchedule:
        mass = float(rng.uniform(*mass_range))
        return cls(mass=mass, onset=int(rng.integers(onset_range[0], onset_range[1] + 1)), steps=steps)

    @property
    def end(self) -> int:
        return self.onset + self.steps

    def added_mass(self, step: int) -> float:
        """Mass (kg) added by the end of control step `step`."""
        return self.mass * float(np.clip((step + 1 - self.onset) / self.steps, 0.0, 1.0))

    def hidden(self) -> dict[str, float]:
        return {"fill_mass": self.mass, "fill_onset": float(self.onset)}
