"""The mistakes people make end in one line that says what to do, exit status 2, no traceback."""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys

import pytest

from tacforcing.client.cli import main
from tacforcing.client.errors import USAGE_EXIT
from tacforcing.client.options import Bounded, ExistingPath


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


# ---------------------------------------------------------------- the mistakes table, every flag
def _flags() -> list[tuple[tuple[str, ...], argparse.Action]]:
    """(command words, action) for every option of every command, bench's subcommands included."""
    from tacforcing.client.cli import build_parser

    found: list[tuple[tuple[str, ...], argparse.Action]] = []

    def walk(parser: argparse.ArgumentParser, words: tuple[str, ...]) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, (*words, name))
            elif action.option_strings and action.dest not in ("help", "version"):
                found.append((words, action))

    walk(build_parser(), ())
    return found


FLAGS = _flags()
NUMERIC = [(w, a) for w, a in FLAGS if isinstance(a.type, Bounded)]
PATHS = [(w, a) for w, a in FLAGS if isinstance(a.type, ExistingPath)]
CHOICES = [(w, a) for w, a in FLAGS if a.choices]


def _id(item: tuple[tuple[str, ...], argparse.Action]) -> str:
    return " ".join(item[0]) + " " + item[1].option_strings[0]


def _out_of_range(kind: Bounded) -> str:
    if kind.above is not None:
        return str(kind.kind(kind.above))
    if kind.low is not None:
        return str(kind.kind(kind.low) - 1)
    return str(kind.kind(kind.high) + 1)


def test_every_numeric_flag_has_a_range():
    plain = [_id(f) for f in FLAGS if f[1].type in (int, float)]
    assert not plain, plain  # a number the parser would take whatever its sign or size
    assert len(NUMERIC) > 60 and len(PATHS) >= 10 and len(CHOICES) >= 10


@pytest.mark.parametrize("item", NUMERIC, ids=_id)
def test_a_numeric_flag_refuses_a_word_in_one_line(item, capsys):
    words, action = item
    assert main([*words, action.option_strings[0], "abc"]) == USAGE_EXIT
    line = one_line(capsys)
    assert f"invalid {action.type.__name__} value: 'abc'" in line and "--help" in line


@pytest.mark.parametrize("item", NUMERIC, ids=_id)
def test_a_numeric_flag_refuses_a_value_out_of_range_in_one_line(item, capsys):
    words, action = item
    value = _out_of_range(action.type)
    assert main([*words, action.option_strings[0], value]) == USAGE_EXIT
    line = one_line(capsys)
    assert action.option_strings[0] in line and f"got {value}" in line


@pytest.mark.parametrize("item", PATHS, ids=_id)
def test_a_path_flag_refuses_a_missing_path_in_one_line(item, tmp_path, capsys):
    words, action = item
    assert main([*words, action.option_strings[0], str(tmp_path / "no-such")]) == USAGE_EXIT
    assert "no such" in one_line(capsys)


@pytest.mark.parametrize("item", CHOICES, ids=_id)
def test_a_choice_flag_refuses_another_word_in_one_line(item, capsys):
    words, action = item
    assert main([*words, action.option_strings[0], "nope"]) == USAGE_EXIT
    assert "invalid choice: 'nope'" in one_line(capsys)


@pytest.mark.parametrize("command", ["run", "collect", "train", "eval", "serve", "demo", "bench"])
def test_an_unknown_flag_is_one_line(command, capsys):
    assert main([command, "--no-such-flag"]) == USAGE_EXIT
    line = one_line(capsys)  # a missing required flag is reported first where there is one
    assert "unrecognized arguments: --no-such-flag" in line or "required" in line


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["serve", "--grpc-port", "99999"], "must be <= 65535"),
        (["run", "--task", "lift_can", "--server", "127.0.0.1:1", "--image-size", "-5"], "must be >= 1"),
        (["serve", "--max-message-mb", "0"], "must be > 0"),
        (["train", "--data", ".", "--out", "x", "--steps", "-1"], "must be >= 1"),
        (["eval", "--checkpoint", "x", "--episodes", "0"], "must be >= 1"),
        (["run", "--task", "lift_can", "--server", "127.0.0.1"], "give HOST:PORT"),
        (["serve", "--context-path", "/no/such/vlm"], "no such"),
    ],
)
def test_the_reported_mistakes_are_one_line(argv, said, capsys):
    assert main(argv) == USAGE_EXIT
    assert said in one_line(capsys)


def test_a_checkpoint_folder_as_data_says_what_data_is(run_folder, tmp_path, capsys):
    argv = ["train", "--data", str(run_folder / "checkpoint"), "--out", str(tmp_path / "run")]
    assert main(argv) == USAGE_EXIT
    line = one_line(capsys)
    assert "is a checkpoint folder" in line and "tacforcing collect" in line


@pytest.mark.parametrize(
    ("encoder", "said"),
    [("clip", "must be 'scratch' or 'hf:PATH'"), ("hf:/no/such/vlm", "no such VLM folder")],
)
def test_a_wrong_context_encoder_is_one_line(encoder, said, tmp_path, capsys):
    from tacforcing.server.training.random_demos import write_random_demos

    write_random_demos(tmp_path / "demos", episodes=2, length=12)
    argv = ["train", "--data", str(tmp_path / "demos"), "--out", str(tmp_path / "run")]
    assert main([*argv, "--context-encoder", encoder]) == USAGE_EXIT
    assert said in one_line(capsys)


def test_a_vlm_folder_of_an_unsupported_family_is_one_line(tmp_path, capsys):
    from tacforcing.server.training.random_demos import write_random_demos

    write_random_demos(tmp_path / "demos", episodes=2, length=12)
    (tmp_path / "smolvlm2").mkdir()
    (tmp_path / "smolvlm2" / "config.json").write_text('{"model_type": "smolvlm"}')
    argv = ["train", "--data", str(tmp_path / "demos"), "--out", str(tmp_path / "run")]
    assert main([*argv, "--context-encoder", f"hf:{tmp_path / 'smolvlm2'}"]) == USAGE_EXIT
    assert "holds a 'smolvlm' model; the hf context encoder takes model_type idefics3" in one_line(capsys)


def _serve(*argv: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "tacforcing.client.cli", "serve", "--random-init", "--size", "tiny", *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_a_host_that_is_not_ours_is_one_line():
    out = _serve("--host", "999.1.1.1", "--grpc-port", "0", "--zmq-port", "-1")
    assert out.returncode == USAGE_EXIT
    (line,) = out.stderr.strip().splitlines()
    assert "--host 999.1.1.1: not an address of this machine" in line


def test_a_busy_openpi_port_names_its_flag():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = _serve("--grpc-port", "-1", "--zmq-port", "-1", "--openpi-port", str(port))
    assert out.returncode == USAGE_EXIT
    (line,) = out.stderr.strip().splitlines()
    assert f"port 127.0.0.1:{port} busy, choose another: --openpi-port N" in line


def test_a_missing_pyarrow_names_the_lerobot_extra():
    from tacforcing.client.errors import extra_for

    assert extra_for("pyarrow") == "lerobot"
