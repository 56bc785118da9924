"""``tacforcing dagger``'s options, written once (light: no torch or simulator import here). They are
the training options (every round trains with them) plus the rounds and their rollouts."""

from __future__ import annotations

from dataclasses import dataclass, field

from tacforcing.server.evaluation.options import task_field
from tacforcing.server.training.options import TrainOptions

# Rollout seeds: far from demonstrations (0 …), evaluation (100 000 …) and held-out expert episodes
# (400 000 …); round r uses DAGGER_SEED0 + r·ROUND_SEEDS + i.
DAGGER_SEED0 = 300_000
ROUND_SEEDS = 10_000


@dataclass
class DaggerOptions(TrainOptions):
    data: str = field(metadata={"help": "the demonstrations round 0 trains on (an npz folder from collect)"})
    out: str = field(
        metadata={"help": "DAgger folder: data/ (every episode), round_R/ (its training), dagger.json"}
    )
    rounds: int = field(
        default=2, metadata={"help": "DAgger rounds after round 0 (the policy trained on the demonstrations)"}
    )
    episodes: int = field(
        default=10,
        metadata={
            "min": 1,
            "max": ROUND_SEEDS,  # more and the rounds' seeds would overlap
            "help": "policy rollouts per task per round, every step labelled by the expert",
        },
    )
    task: str = task_field()
    rollout_seed0: int = field(
        default=DAGGER_SEED0, metadata={"help": f"round R rolls out on seeds SEED0 + R·{ROUND_SEEDS} + i"}
    )
