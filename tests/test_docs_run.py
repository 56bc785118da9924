"""Docs that run: every fenced Python and shell block of README.md, docs/ and the sub-READMEs is
executed, so a snippet cannot drift from the code it documents.

Which blocks: those tagged ``python`` / ``bash`` / ``sh`` / ``shell``, and untagged ones whose every
command line starts with a command (``tacforcing``, ``python``, ``bash`` …); diagrams and file
layouts are text. A line with ``[…]`` or ``A|B|C`` in its arguments is a usage synopsis, not a command.

How (the small-size marker, one rule for every page): each block runs in a fresh folder that links
the top-level folders of a copy of the repository, so its relative paths work and what it writes
never reaches the repository (checked: ``git status`` is the same after the test).
Long jobs run at small sizes: ``--episodes N`` → 1, ``--steps N`` → 2, ``--rounds N`` → 1 (``run``
also gets ``--max-steps 10``). Servers bind 127.0.0.1 on free ports (``--host``/``--*-port``
rewritten) and are stopped once listening. Addresses of a server the page assumes
(``127.0.0.1:50051``, ``GPU_BOX:5555``, ``tcp://127.0.0.1:5555``) point at the shipped checkpoint,
served by this test on free ports. Demonstrations a line reads (``--data data/X``) that the block
has not written are recorded first, one episode of lift_can. A line that cannot run here is
skipped with its reason (:data:`CANNOT`); a block that takes a minute runs under ``-m slow``
(:data:`SLOW`).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC_GLOBS = ("README.md", "docs/*.md", "*/README.md", "protos/*.md")
SHELL_TAGS = ("bash", "sh", "shell", "console")
COMMANDS = (".venv/bin/tacforcing", "tacforcing", "python", "python3", "bash", "torchrun", "pip")
COMMANDS += ("docker", "kubectl", "sudo", "mkdir", "curl", "systemctl", "export")
BIN = Path(sys.executable).parent
# (pattern of a command line or a Python block, why it cannot run in this test)
CANNOT = (
    (r"--device cuda", "needs a GPU (CUDA)"),
    (
        r"\b(sudo|docker|kubectl|systemctl|journalctl|systemd-analyze) ",
        "needs root, systemd, a container daemon or a cluster",
    ),
    (r"^(mkdir|cp|curl|export) ", "a step of a deployment above (files outside this repository)"),
    (r"^bash deploy/quickstart\.sh", "the quickstart itself: CI runs its test command (.ci/run)"),
    (r"ablation\.sh", "the ablation: hours of training (experiments/ablation.sh)"),
    (r"hf:/|/models/|/srv/models", "needs real VLM weights in a local folder (nothing downloads)"),
    (r"from openpi_client", "needs openpi-client in its own venv: tests/serving/test_openpi_client.py"),
    (r"nginx", "needs nginx: tests/serving/test_affinity_proxy.py"),
)


@dataclass(frozen=True)
class Block:
    page: str
    line: int
    kind: str  # "python" or "shell"
    text: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}"


def _pages() -> list[Path]:
    return sorted({p for pattern in DOC_GLOBS for p in ROOT.glob(pattern)})


def _commands(text: str) -> list[str]:
    """The block's command lines (continuations joined, comments and blank lines dropped)."""
    joined = re.sub(r"\\\n\s*", " ", text)
    lines = [line.split(" #", 1)[0].strip() for line in joined.splitlines()]
    return [line for line in lines if line and not line.startswith("#")]


def _kind(tag: str, text: str) -> str | None:
    if tag in ("python", "py"):
        return "python"
    if tag in SHELL_TAGS:
        return "shell"
    lines = _commands(text)
    return "shell" if tag == "" and lines and all(line.startswith(COMMANDS) for line in lines) else None


def blocks() -> list[Block]:
    found = []
    for page in _pages():
        fence = re.compile(r"^ *```([\w-]*)\n(.*?)^ *```", re.S | re.M)
        source = page.read_text()
        for match in fence.finditer(source):
            kind = _kind(match.group(1), match.group(2))
            if kind:
                line = source.count("\n", 0, match.start()) + 1
                found.append(Block(str(page.relative_to(ROOT)), line, kind, match.group(2)))
    return found


def cannot(text: str) -> str | None:
    for pattern, reason in CANNOT:
        if re.search(pattern, text, re.M):
            return reason
    return None


def synopsis(line: str) -> bool:
    return bool(re.search(r"\[--|\w\|\w", line.split(" #")[0]))


@pytest.fixture(scope="module")
def served():
    """The shipped checkpoint on free ports: {"grpc": address, "zmq": address}."""
    from tacforcing.server.assets import demo_checkpoint
    from tacforcing.server.model import TacForcingPolicy
    from tacforcing.server.serving.app import AppOptions, ServingApp
    from tacforcing.server.serving.grpc_service import GrpcOptions
    from tacforcing.server.serving.zmq_service import ZmqOptions

    policy = TacForcingPolicy.from_pretrained(demo_checkpoint(), "cpu")
    app = ServingApp(policy, AppOptions(grpc=GrpcOptions(port=0), zmq=ZmqOptions(port=0), drain_s=0.0))
    yield {name: app.address(name) for name in ("grpc", "zmq")}
    app.drain()


def _status() -> str:
    out = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True)
    return out.stdout if out.returncode == 0 else ""


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory) -> Path:
    """A copy of the repository's files (a documented command may write into results/ or
    tests/golden/: never into the repository itself, which this test checks at the end)."""
    before = _status()
    copy = tmp_path_factory.mktemp("repository")
    skip = shutil.ignore_patterns(".git", ".venv", "*.egg-info", "__pycache__", "data", "runs")
    for entry in ROOT.iterdir():
        if entry.name not in (".git", ".venv", "build") and not entry.name.endswith(".egg-info"):
            (shutil.copytree if entry.is_dir() else shutil.copy2)(
                entry, copy / entry.name, **_opts(entry, skip)
            )
    yield copy
    assert _status() == before, "a documented command changed the repository"


def _opts(entry: Path, skip) -> dict:  # noqa: ANN001 - shutil's ignore callable
    return {"ignore": skip, "symlinks": True} if entry.is_dir() else {}


@pytest.fixture
def folder(tmp_path: Path, sandbox: Path) -> Path:
    """A fresh working folder that sees the copied repository's top-level folders."""
    for entry in sandbox.iterdir():
        (tmp_path / entry.name).symlink_to(entry)
    return tmp_path


def _env() -> dict[str, str]:
    return {**os.environ, "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _addresses(text: str, served: dict[str, str]) -> str:
    zmq_port = served["zmq"].rsplit(":", 1)[1]
    text = re.sub(r"tcp://127\.0\.0\.1:5555", f"tcp://127.0.0.1:{zmq_port}", text)
    return text.replace("127.0.0.1:50051", served["grpc"]).replace("127.0.0.1:5555", served["zmq"])


def small(line: str, served: dict[str, str]) -> list[str]:
    """One documented command line as this test runs it (the rules of the module docstring)."""
    words = shlex.split(line.rstrip("&").strip())
    if words[0] in ("tacforcing", ".venv/bin/tacforcing", "torchrun"):
        words[0] = str(BIN / Path(words[0]).name)
    elif words[0] in ("python", "python3"):
        words[0] = sys.executable
    flags = {"--episodes": "1", "--steps": "2", "--rounds": "1", "--host": "127.0.0.1"}
    flags |= {f"--{p}-port": "0" for p in ("grpc", "zmq", "openpi", "metrics")}
    out = [flags[words[i - 1]] if i and words[i - 1] in flags else w for i, w in enumerate(words)]
    if "run" in out and "--server" in out:
        at = out.index("--server") + 1
        transport = out[out.index("--transport") + 1] if "--transport" in out else "grpc"
        out[at] = served[transport]
        out += ["--max-steps", "10"]
    if "train" in out and "--steps" not in out:
        out += ["--steps", "2"]
    return out


def _serve(argv: list[str], cwd: Path) -> None:
    """Start a documented server, see it listen, stop it: the command works as written."""
    proc = subprocess.Popen(argv, cwd=cwd, env=_env(), stderr=subprocess.PIPE, text=True)
    seen: list[str] = []
    try:
        end = time.monotonic() + 180
        while time.monotonic() < end:
            line = proc.stderr.readline()
            assert line, "serve ended:\n" + "".join(seen)
            seen.append(line)
            if "listening" in line:
                return
        raise AssertionError("serve did not listen within 180 s:\n" + "".join(seen))
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)


# --data or a first argument under data/ that no line of the block writes: recorded first
NEEDS_DEMOS = re.compile(r"(?:--data |lerobot_collect )(data/[\w.-]+)")
RECORD = "tacforcing collect --task lift_can --episodes 1 --out {} --image-size 32"


def _run(line: str, served: dict[str, str], cwd: Path) -> None:
    argv = small(line, served)
    out = subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{line}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"


def _shell(block: Block, served: dict[str, str], cwd: Path) -> None:
    ran = 0
    for line in _commands(block.text):
        if synopsis(line) or cannot(line):
            continue
        for demos in NEEDS_DEMOS.findall(line):
            if not (cwd / demos).exists():  # recorded as the page that shows it does, small
                _run(RECORD.format(demos), served, cwd)
        argv = small(line, served)
        if "serve" in argv[1:2]:
            _serve(argv, cwd)
        else:
            _run(line, served, cwd)
        ran += 1
    if not ran:
        reasons = {cannot(line) or "a usage synopsis" for line in _commands(block.text)}
        pytest.skip("; ".join(sorted(reasons)))


BLOCKS = blocks()
# (pattern, why the block runs only under -m slow): still run, not by default
SLOW = ((r"^torchrun ", "two training processes start (DDP): about a minute on two shared cores"),)


def _param(block: Block):  # noqa: ANN202 - a pytest ParameterSet
    slow = [reason for pattern, reason in SLOW if re.search(pattern, block.text, re.M)]
    return pytest.param(block, id=str(block), marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("block", [_param(b) for b in BLOCKS])
def test_the_documented_block_runs(block: Block, served, folder):
    if block.kind == "python":
        if reason := cannot(block.text):
            pytest.skip(reason)
        code = _addresses(block.text, served)
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=folder, env=_env(), capture_output=True, text=True, timeout=600
        )
        assert out.returncode == 0, out.stderr[-3000:]
        return
    _shell(Block(block.page, block.line, block.kind, _addresses(block.text, served)), served, folder)


def test_the_pages_hold_runnable_blocks():
    pages = {b.page for b in BLOCKS}
    assert {"client/README.md", "sim_robot/README.md"} <= pages and len(BLOCKS) >= 8, pages
