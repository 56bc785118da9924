"""Golden numerics: the shipped checkpoint's fixed-seed chunk equals tests/golden/demo_block.npz to 1e-6.

After retraining the demo checkpoint, regenerate the file (the observation follows the new config):
    .venv/bin/python -m tacforcing.server.golden --write tests/golden/demo_block.npz
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tacforcing.server.golden import drift, golden_chunk

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "demo_block.npz"


def test_shipped_checkpoint_matches_its_golden_chunk():
    with np.load(GOLDEN) as stored:
        assert drift(dict(stored), golden_chunk()) is None


def test_a_drift_or_another_checkpoint_is_reported():
    with np.load(GOLDEN) as f:
        stored = dict(f)
    moved = {**stored, "blocks": stored["blocks"] + 2e-6}
    assert "drifted" in drift(stored, moved)
    assert "regenerate" in drift(stored, {**stored, "model_id": np.array("another")})
