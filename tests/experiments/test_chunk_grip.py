"""The planned-grip table: one row per expert chunk, the policy's and the expert's thumb in mm."""

from experiments.chunk_grip import RH_THUMB, STEPS, grip_rows
from experiments.offline_metrics import expert_chunks
from tests.client.conftest import K
from tests.experiments.test_offline_metrics import policy


def test_rows_put_the_policy_beside_the_expert_at_the_chunk_steps():
    chunks = expert_chunks("lift_can", range(1), num_blocks=K, block=5, image_size=16)
    rows = grip_rows(policy("tacforcing"), chunks)
    assert [(r["seed"], r["start"]) for r in rows] == [(c.seed, c.start) for c in chunks]
    shown = [s for s in STEPS if s < K * 5]
    first = rows[0]
    assert first["expert_mm"] == [round(float(chunks[0].actions[s, RH_THUMB]) * 1e3, 1) for s in shown]
    assert len(first["policy_mm"]) == len(shown)
