"""The mistakes people make end in one line that says what to do, exit status 2, no traceback."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from tacforcing.client.cli import main
from tacforcing.client.errors import USAGE_EXIT


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A training run folder as `tacforcing train --out RUN` leaves it: RUN/checkpoint/…"""
    from tacforcing.server.model import random_policy, save_checkpoint
    from tacforcing.server.serving.random_init import sim_robot_config

    run = tmp_path_factory.mktemp("runs") / "lift-s0"
    policy = random_policy(sim_robot_config("tiny").replace(image_size=(16, 16)))
    save_checkpoint(run / "checkpoint", policy.model, policy.norm, meta={})
    (run / "log.jsonl").write_text("{}\n")
    return run


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--task", "lift-can", "--server", "127.0.0.1:1"],
        ["collect", "--task", "lift-can", "--episodes", "1", "--out", "unused"],
        ["eval", "--task", "lift-can", "--checkpoint", "unused"],
        ["demo", "--task", "Lift_Can"],
    ],
)
def test_a_misspelt_task_names_the_right_one(argv, capsys):
    assert main(argv) == USAGE_EXIT
    line = one_line(capsys)
    assert "did you mean 'lift_can'?" in line and "choose from" in line


def test_eval_on_a_run_folder_names_its_checkpoint(run_folder, capsys):
    assert (
        main(["eval", "--checkpoint", str(run_folder), "--task", "lift_can", "--episodes", "1"]) == USAGE_EXIT
    )
    assert f"pass {run_folder / 'checkpoint'}" in one_line(capsys)


def test_eval_on_a_misspelt_checkpoint_path_suggests_the_folder(run_folder, capsys):
    wrong = run_folder / "chekpoint"
    assert main(["eval", "--checkpoint", str(wrong), "--task", "lift_can", "--episodes", "1"]) == USAGE_EXIT
    assert f"did you mean '{run_folder / 'checkpoint'}'?" in one_line(capsys)


def test_eval_on_a_path_that_does_not_exist(tmp_path, capsys):
    assert main(["eval", "--checkpoint", str(tmp_path / "no" / "such"), "--episodes", "1"]) == USAGE_EXIT
    assert "no such checkpoint folder" in one_line(capsys)


def test_train_on_a_misspelt_data_folder(tmp_path, capsys):
    (tmp_path / "demos32").mkdir()
    argv = ["train", "--data", str(tmp_path / "demo32"), "--out", str(tmp_path / "run")]
    assert main(argv) == USAGE_EXIT
    assert f"did you mean '{tmp_path / 'demos32'}'?" in one_line(capsys)


def _cpu_only_torch() -> bool:
    import torch

    return torch.version.cuda is None


@pytest.mark.skipif(not _cpu_only_torch(), reason="this torch has CUDA")
@pytest.mark.parametrize(
    "argv",
    [
        ["serve", "--random-init", "--size", "tiny", "--grpc-port", "-1", "--zmq-port", "-1"],
        ["eval", "--task", "lift_can", "--episodes", "1"],
        ["train", "--data", "."],
        ["bench", "serve", "--quick", "--max-level", "1"],  # before any server process starts
    ],
)
def test_cuda_on_a_cpu_only_torch_says_what_to_install(argv, capsys, tmp_path, run_folder):
    argv = [a if a != "." else str(tmp_path) for a in argv]
    if argv[0] == "eval":
        argv += ["--checkpoint", str(run_folder / "checkpoint")]
    if argv[0] == "train":
        from tacforcing.server.training.random_demos import write_random_demos

        write_random_demos(tmp_path, episodes=2, length=12)
        argv += ["--out", str(tmp_path / "run")]
    assert main([*argv, "--device", "cuda"]) == USAGE_EXIT
    line = one_line(capsys)
    assert "has no CUDA: install a CUDA build" in line and "--device cpu" in line


@pytest.mark.parametrize("listener", ["--grpc-port", "--zmq-port"])
def test_a_busy_port_says_choose_another(listener):
    other = "--zmq-port" if listener == "--grpc-port" else "--grpc-port"
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        argv = ["serve", "--random-init", "--size", "tiny", listener, str(port), other, "-1"]
        out = subprocess.run(  # a subprocess: were the check to miss, serve would run until killed
            [sys.executable, "-m", "tacforcing.client.cli", *argv],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert out.returncode == USAGE_EXIT
    (line,) = out.stderr.strip().splitlines()
    assert f"port 127.0.0.1:{port} busy, choose another: {listener} N" in line


@pytest.mark.parametrize(("module", "extra"), [("mujoco", "sim"), ("rerun", "viz"), ("torch", "server")])
def test_a_missing_module_names_its_extra(module, extra, monkeypatch, capsys):
    import tacforcing.server.evaluation.commands as commands

    def missing(_opts: object) -> int:
        raise ModuleNotFoundError(f"No module named {module!r}", name=module)

    monkeypatch.setattr(commands, "eval_command", missing)
    assert main(["eval", "--checkpoint", "x"]) == USAGE_EXIT
    assert f"missing module '{module}': pip install 'tacforcing[{extra}]'" in one_line(capsys)


def test_a_broken_module_of_ours_keeps_its_traceback(monkeypatch):
    import tacforcing.server.evaluation.commands as commands

    def broken(_opts: object) -> int:
        raise ModuleNotFoundError("No module named 'tacforcing.server.nope'", name="tacforcing.server.nope")

    monkeypatch.setattr(commands, "eval_command", broken)
    with pytest.raises(ModuleNotFoundError):  # a bug of ours, not a missing extra
        main(["eval", "--checkpoint", "x"])
