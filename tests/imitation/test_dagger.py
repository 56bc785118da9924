"""DAgger: rollouts through the in-process evaluation path are labelled by the expert on the states the
policy visited, stored one episode at a time and resumed; rounds train on frozen, growing manifests."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tacforcing.server.imitation.dagger import (  # noqa: E402
    collect_rollouts,
    contiguous_runs,
    quiet_loop,
    run_dagger,
)
from tacforcing.server.imitation.options import DaggerOptions  # noqa: E402
from tacforcing.server.imitation.store import RolloutStore, round_view, seed_data  # noqa: E402
from tacforcing.server.model import TacForcingPolicy  # noqa: E402
from tacforcing.server.model.tacforcing import TacForcingModel  # noqa: E402
from tacforcing.sim.collect import collect  # noqa: E402
from tacforcing.sim.dataset import open_dataset, read_manifest, write_manifest  # noqa: E402
from tests.client.conftest import safe_norm, sim_config  # noqa: E402
from tests.expert_labels import expert_replay  # noqa: E402

SEEDS = [300_000, 300_001]


@pytest.fixture(scope="module")
def policy() -> TacForcingPolicy:
    import torch

    torch.manual_seed(0)
    config = replace(sim_config(), mode="tacforcing")
    return TacForcingPolicy(TacForcingModel(config), safe_norm(config), model_id="random-dagger-test")


@pytest.fixture(scope="module")
def rollouts(policy, tmp_path_factory):
    data = tmp_path_factory.mktemp("dagger") / "data"
    data.mkdir()
    store = RolloutStore(data, 1, policy.model_id)
    collect_rollouts(policy, ["lift_can"], SEEDS, store, progress=False)
    return data


def test_rollout_labels_are_the_experts_on_the_states_the_policy_visited(rollouts):
    ds = open_dataset(rollouts)
    entry, ep = ds.episodes[0], ds.load(0)
    assert entry["executor"] == "policy" and entry["round"] == 1 and entry["seed"] == SEEDS[0]
    assert np.array_equal(ep["actions"], expert_replay("lift_can", SEEDS[0], ep["tactile"], 32))
    with np.load(rollouts / entry["file"]) as z:
        executed = z["executed"]
    assert executed.shape == ep["actions"].shape
    assert np.abs(executed - ep["actions"]).max() > 1e-3  # the simulator ran the policy, not the expert
    assert ep["images"].shape[1:] == (3, 32, 32, 3) and ep["images"][-1].max() > 0  # every step rendered
    assert entry["label_gap_mm"]["grip"] > 0
    assert all(r["step"] % 5 == 0 for e in ds.episodes for r in e["reactions"])  # at expert boundaries


def test_rollouts_resume_with_the_missing_episodes_only(rollouts, policy):
    manifest = read_manifest(rollouts)
    kept = manifest["episodes"][0]
    write_manifest(rollouts, {**manifest, "episodes": [kept]})
    store = RolloutStore(rollouts, 1, policy.model_id)
    collect_rollouts(policy, ["lift_can"], SEEDS, store, progress=False)
    episodes = read_manifest(rollouts)["episodes"]
    assert [e["seed"] for e in episodes] == SEEDS and episodes[0] == kept


def test_an_episode_the_loop_gave_up_is_stored_as_aborted_and_an_interrupted_one_is_not():
    from tacforcing.server.imitation.labelling import LabellingRobot

    stored = []
    robot = LabellingRobot("lift_can", 16, lambda seed, arrays, info: stored.append((seed, arrays, info)))
    robot.reset(seed=7)
    for _ in range(3):
        robot.apply(robot.last_target())
    robot.reset(seed=8)  # the loop moved on: seed 7 ended before its task did
    assert [(s, len(a["actions"]), i["failure"]) for s, a, i in stored] == [(7, 3, "aborted")]
    robot.apply(robot.last_target())
    robot.close()  # an interrupted run: nothing stored
    assert len(stored) == 1 and robot.dropped == 1


def test_rollouts_keep_the_loops_per_block_warnings_quiet_and_restore_them(caplog):
    import logging

    loop = logging.getLogger("tacforcing.client.loop")
    with caplog.at_level(logging.WARNING, logger="tacforcing.client.loop"):
        with quiet_loop():
            loop.warning("step 3: REJECTED")
            loop.error("a real error")
        assert loop.level == logging.WARNING  # what it was before
        loop.warning("after the rollouts")
    assert [r.getMessage() for r in caplog.records] == ["a real error", "after the rollouts"]


def test_contiguous_runs():
    assert contiguous_runs([5, 1, 2, 3, 7, 8]) == [(1, 3), (5, 1), (7, 2)]
    assert contiguous_runs([]) == []


def test_round_views_hold_earlier_rounds_and_stay_frozen(tmp_path):
    from tacforcing.server.training.random_demos import write_random_demos

    demos = write_random_demos(tmp_path / "demos", episodes=2)
    root = tmp_path / "run"
    seed_data(root / "data", demos)
    store = read_manifest(root / "data")
    later = {**store["episodes"][0], "round": 1}
    write_manifest(root / "data", {**store, "episodes": [*store["episodes"], later]})
    assert len(open_dataset(round_view(root, 0))) == 2  # round 0: the demonstrations only
    view = open_dataset(round_view(root, 1))
    assert len(view) == 3 and view.load(2)["actions"].shape[1] == 16  # files resolve into data/
    write_manifest(root / "data", store)
    assert len(open_dataset(round_view(root, 1))) == 3  # frozen when first written


@pytest.mark.slow
def test_dagger_rounds_train_roll_out_aggregate_and_resume(tmp_path):
    demos = tmp_path / "demos"
    collect(["lift_can"], 2, str(demos), seed=0, image_size=16, progress=False)
    opts = DaggerOptions(
        data=str(demos),
        out=str(tmp_path / "dagger"),
        task="lift_can",
        rounds=0,
        episodes=1,
        steps=2,
        batch_size=2,
        warmup=1,
        val_every=2,
    )
    first = run_dagger(opts)
    assert [r["round"] for r in first["rounds"]] == [0] and first["rounds"][0]["rollout_episodes"] == 1
    state = tmp_path / "dagger" / "round_0" / "train" / "train_state.pt"
    stamp = state.stat().st_mtime_ns
    record = run_dagger(replace(opts, rounds=1))
    assert state.stat().st_mtime_ns == stamp  # round 0 was not trained again
    assert [r["trained_on_episodes"] for r in record["rounds"]] == [2, 3]  # + round 0's rollout
    assert json.loads((tmp_path / "dagger" / "dagger.json").read_text()) == record
    assert len(read_manifest(tmp_path / "dagger" / "data")["episodes"]) == 4
