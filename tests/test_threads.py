"""The thread policy: torch's threads and OpenMP's wait policy for the libraries that load later,
numpy's BLAS pool capped now where it is loaded already."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tacforcing.client.threads import apply_thread_policy

_PROBE = """
import json, os, sys
from tacforcing.client.threads import apply_thread_policy
policy = apply_thread_policy(int(sys.argv[1]), int(sys.argv[2]))
import numpy, torch
from threadpoolctl import threadpool_info
blas = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
print(json.dumps({"policy": policy.record(), "torch": torch.get_num_threads(), "blas": blas,
                  "wait": os.environ["OMP_WAIT_POLICY"]}))
"""


def _probe(*args: str, env: dict[str, str] | None = None) -> dict:
    env = {k: v for k, v in (env or os.environ).items() if not k.endswith(("_NUM_THREADS", "WAIT_POLICY"))}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, *args], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def test_before_torch_loads_its_threads_and_waiting_are_chosen():
    pytest.importorskip("torch")
    pytest.importorskip("threadpoolctl")
    seen = _probe("1", "1")
    assert seen["torch"] == 1 and seen["wait"] == "PASSIVE"
    assert seen["blas"] and set(seen["blas"]) == {1}  # numpy loaded after: the environment capped it
    assert seen["policy"]["blas_capped_by"] == "environment"


def test_a_blas_pool_already_loaded_is_capped_at_run_time(monkeypatch):
    pytest.importorskip("threadpoolctl")
    import numpy  # noqa: F401 - loaded before the policy, as the CLI loads it
    from threadpoolctl import threadpool_info, threadpool_limits

    from tacforcing.client import threads

    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
        monkeypatch.setenv(name, "")  # restored after the test, as is every pool below
    monkeypatch.setattr(threads, "_LIMITERS", [])
    monkeypatch.delitem(sys.modules, "torch", raising=False)  # this process's torch keeps its count
    with threadpool_limits(limits=None):
        policy = apply_thread_policy(2, 1)
        assert policy.blas_capped_by == "threadpoolctl"
        assert {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"} == {1}
        threads._LIMITERS[0].restore_original_limits()


def test_counts_must_be_positive():
    with pytest.raises(ValueError, match="thread counts"):
        apply_thread_policy(0)


_COMMAND = """
import argparse, sys
from tacforcing.server.commands import command
parser = argparse.ArgumentParser()
command(parser.add_subparsers(), "probe", "probe", __import__("tests.threads_probe").threads_probe.ProbeOptions,
        "tests.threads_probe:report")
args = parser.parse_args(["probe", *sys.argv[1:]])
sys.exit(args.func(args))
"""


@pytest.mark.parametrize(
    ("argv", "env", "threads"), [(["--torch-threads", "1"], {}, 1), ([], {"OMP_NUM_THREADS": "1"}, 1)]
)
def test_server_commands_set_the_policy_before_their_body_loads_torch(argv, env, threads):
    pytest.importorskip("torch")
    clean = {k: v for k, v in os.environ.items() if not k.endswith(("_NUM_THREADS", "WAIT_POLICY"))}
    out = subprocess.run(
        [sys.executable, "-c", _COMMAND, *argv],
        env={**clean, **env},
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout) == {"torch": threads, "wait": "PASSIVE"}
