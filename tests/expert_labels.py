"""The scripted expert's commands when it reads given touch: what a label of those states must be."""

from __future__ import annotations

import numpy as np


def expert_replay(task: str, seed: int, tactile: np.ndarray, image_size: int = 16) -> np.ndarray:
    """(T, d_a) commands of ``task``'s expert on episode ``seed`` when it reads ``tactile[t]`` at step t
    (it reads touch only at its block boundaries; its plan is indexed by time)."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, image_size=image_size, render=False)
    env.reset(seed=seed)
    expert = make_expert(task, env)
    expert.reset()
    actions = np.stack([expert.act({"tactile": tactile[t]}) for t in range(len(tactile))])
    env.close()
    return actions
