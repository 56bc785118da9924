"""Record the fingertip sensor's golden file: the raw MuJoCo readouts it sampled over a few control
periods of expert episodes, the maps it produced from them, and noisy maps from a seeded generator.

The inputs are stored as plain arrays (contacts, solver forces, body motion), not as a scene, so the
golden test feeds the sensor the same numbers whatever later happens to the scenes and tasks.
Regenerate only when the sensor's output is meant to change:

    MUJOCO_GL=egl python tests/golden/make_tactile_golden.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).with_name("tactile_readout.npz")
# (task, seed, control steps to run, control steps to keep: the contact-rich stretch of each)
EPISODES = (("lift_can", 3, 60, range(24, 60, 6)), ("wipe_board", 1, 70, range(34, 70, 6)))
_CONTACT = ("geom", "pos", "frame", "efc_address")
_DATA = ("efc_force", "cvel", "subtree_com", "geom_xpos", "geom_xmat")
MODEL_FIELDS = ("geom_bodyid", "body_rootid", "geom_size")


def snapshot(model, data) -> dict[str, np.ndarray]:  # noqa: ANN001 - mujoco.MjModel, mujoco.MjData
    """The fields of one physics step that the sensor reads, copied. Rows no contact refers to are
    zeroed (the file stays small, and a sensor that read them would show it); the solver forces are
    kept as three per contact, in contact order, with each contact's address pointing there."""
    n = data.ncon
    out = {k: np.array(getattr(data.contact, k)[:n]) for k in _CONTACT}
    rows = np.maximum(out["efc_address"], 0)[:, None] + np.arange(3)
    out["efc_force"] = np.where(out["efc_address"][:, None] >= 0, data.efc_force[rows], 0.0).ravel()
    out["efc_address"] = 3 * np.arange(n)
    out.update({k: np.zeros_like(getattr(data, k)) for k in _DATA[1:]})
    geoms = np.unique(out["geom"])
    bodies = model.geom_bodyid[geoms]
    roots = model.body_rootid[bodies]
    out["cvel"][bodies] = data.cvel[bodies]
    out["subtree_com"][roots] = data.subtree_com[roots]
    out["geom_xpos"][geoms] = data.geom_xpos[geoms]
    out["geom_xmat"][geoms] = data.geom_xmat[geoms]
    return out


def _record_episode(task: str, seed: int, steps: int, keep: range) -> dict[str, list]:
    """One episode's model fields and, for each kept control period, its samples and maps."""
    from tacforcing.sim import make_expert
    from tacforcing.sim.env import TacForcingEnv

    env = TacForcingEnv(task, seed=seed, render=False, tactile_noise=False)
    sensor, model = env.physics.sensor, env.physics.model
    taken: list[dict] = []
    original = sensor.sample

    def recording_sample(data) -> None:  # noqa: ANN001 - an mujoco.MjData
        taken.append(snapshot(model, data))
        original(data)

    sensor.sample = recording_sample
    expert = make_expert(task, env)
    obs, _ = env.reset()
    expert.reset()
    periods: dict[str, list] = {"samples": [], "maps": []}
    for step in range(steps):
        taken.clear()
        obs, *_ = env.step(expert.act(obs))
        if step in keep:
            periods["samples"].append(list(taken))
            periods["maps"].append(obs["tactile"].copy())
    periods["model"] = {k: np.array(getattr(model, k)) for k in MODEL_FIELDS}
    periods["model"].update(ngeom=np.array(model.ngeom), pads=np.array(sensor.pads))
    env.close()
    return periods


def _flatten(name: str, episode: dict[str, list]) -> dict[str, np.ndarray]:
    """One episode as a few arrays: samples stacked (contacts concatenated, ``ncon`` per sample),
    ``per_period`` samples in each period, the maps stacked."""
    samples = [s for period in episode["samples"] for s in period]
    arrays = {f"{name}/model/{k}": v for k, v in episode["model"].items()}
    arrays[f"{name}/maps"] = np.stack(episode["maps"])
    arrays[f"{name}/per_period"] = np.array([len(p) for p in episode["samples"]])
    arrays[f"{name}/ncon"] = np.array([len(s["geom"]) for s in samples])
    for k in (*_CONTACT, "efc_force"):
        arrays[f"{name}/{k}"] = np.concatenate([s[k] for s in samples])
    for k in _DATA[1:]:
        arrays[f"{name}/{k}"] = np.stack([s[k] for s in samples])
    return arrays


def _noise_case(maps: np.ndarray) -> dict[str, np.ndarray]:
    from tacforcing.sim.tactile import add_noise

    noisy = maps.copy()
    add_noise(noisy, np.random.default_rng(1234))
    return {"noise/clean": maps, "noise/seed": np.array(1234), "noise/noisy": noisy}


def main() -> None:
    arrays: dict[str, np.ndarray] = {}
    for task, seed, steps, keep in EPISODES:
        arrays.update(_flatten(task, _record_episode(task, seed, steps, keep)))
    arrays.update(_noise_case(arrays[f"{EPISODES[0][0]}/maps"][2]))
    np.savez_compressed(OUT, **arrays)
    print(f"{len(arrays)} arrays -> {OUT} ({OUT.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
