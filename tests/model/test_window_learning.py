"""The schedule window on our model: with large in-chunk corrections, a small schedule window lets far
blocks still follow touch, where the paper's schedule (w = K) has already committed them.

Slow (a few minutes): run by hand with ``pytest -m slow tests/model/test_window_learning.py -s``.
"""

import pytest

from .test_learning import per_block_error, train

LARGE = 2.5  # correction size in normalised action units (≈ 1.4σ of the actions)


@pytest.mark.slow
def test_small_window_follows_large_corrections_better_than_paper_schedule():
    errors = {}
    for name, cfg in {"w=K": {}, "w=2": {"window": 2}, "w=1": {"window": 1}}.items():
        model = train("tacforcing", steps=600, amplitude=LARGE, **cfg)
        errors[name] = per_block_error(model, amplitude=LARGE)
    print({k: [round(x, 3) for x in v.tolist()] for k, v in errors.items()})
    far = slice(2, None)  # blocks 3…K: committed at λ ≥ 2/3 under the paper schedule before touch arrives
    assert errors["w=1"][far].mean() < errors["w=K"][far].mean()
