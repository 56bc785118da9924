"""Each training process's device under torchrun (pure: no GPU needed)."""

from __future__ import annotations

import pytest

from tacforcing.server.training.devices import placement


def test_bare_cuda_under_torchrun_is_one_gpu_per_local_rank():
    for rank in range(4):
        where = placement("cuda", {"WORLD_SIZE": "4", "LOCAL_RANK": str(rank), "RANK": str(rank + 4)})
        assert (where.device, where.cuda_index, where.backend) == (f"cuda:{rank}", rank, "nccl")


@pytest.mark.parametrize(
    ("device", "env", "expected", "index"),
    [
        ("cuda", {}, "cuda", 0),  # no torchrun: the current GPU
        ("cuda:2", {"WORLD_SIZE": "2", "LOCAL_RANK": "1"}, "cuda:2", 2),  # an explicit index is kept
        ("cpu", {"WORLD_SIZE": "2", "LOCAL_RANK": "1"}, "cpu", None),
    ],
)
def test_other_devices_are_kept(device, env, expected, index):
    where = placement(device, env)
    assert (where.device, where.cuda_index) == (expected, index)


def test_cpu_ranks_use_gloo_whatever_the_host_has():
    assert placement("cpu", {"WORLD_SIZE": "2", "LOCAL_RANK": "0"}).backend == "gloo"
    assert placement("cpu", {}).world == 1
