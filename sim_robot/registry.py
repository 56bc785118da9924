"""Task names and their gymnasium ids (import-light: strings only)."""

from __future__ import annotations

TASKS: tuple[str, ...] = ("lift_can", "insert_peg", "wipe_board", "lift_bar")
GYM_IDS: dict[str, str] = {t: "tacforcing/" + "".join(p.title() for p in t.split("_")) + "-v0" for t in TASKS}


def register_gym_ids() -> None:
    """Register every task with gymnasium (idempotent); `gymnasium.make(id)` then builds our env."""
    try:
        import gymnasium
    except ModuleNotFoundError:  # the sim extra is not installed: nothing to register
        return
    for task, gym_id in GYM_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(gym_id, entry_point="tacforcing.sim.env:TacForcingEnv", kwargs={"task": task})
