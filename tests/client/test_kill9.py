"""Real server processes: kill -9 mid-chunk under a real `tacforcing run` (realtime, ZeroMQ) — the
robot holds from the next tick, at its last target, and plays blocks again after the restart — and
a SIGTERM drain that serves live sessions and refuses new ones."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tacforcing.client.realtime import fifo_allowed
from tacforcing.server.model import save_checkpoint
from tests.client.conftest import IMAGE

TACFORCING = str(Path(sys.executable).with_name("tacforcing"))
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
# The replacement server: imports and loads first, binds only when told (a cold start would spend
# the robot's whole reconnect budget importing torch).
LATER = """
import sys
from pathlib import Path
from tacforcing.server.model import TacForcingPolicy, load_checkpoint
from tacforcing.server.serving.app import AppOptions, ServingApp
from tacforcing.server.serving.zmq_service import ZmqOptions
model, norm, _ = load_checkpoint(Path(sys.argv[1]))
policy = TacForcingPolicy(model, norm, "cpu", model_id="kill9")
print("loaded", flush=True)
sys.stdin.readline()
app = ServingApp(policy, AppOptions(grpc=None, zmq=ZmqOptions(port=int(sys.argv[2])), drain_s=0.0))
print("serving", flush=True)
sys.stdin.readline()
app.drain()
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(stream, text: str, limit_s: float = 300.0) -> None:
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        line = stream.readline()
        if text in line:
            return
        assert line, f"process ended before printing {text!r}"
    raise AssertionError(f"no {text!r} within {limit_s} s")


def test_kill9_mid_chunk_under_tacforcing_run(sim_policy, tmp_path):
    ckpt = save_checkpoint(tmp_path / "ckpt", sim_policy.model, sim_policy.norm)
    port, out = _free_port(), tmp_path / "run.json"
    serve = [TACFORCING, "serve", "--checkpoint", str(ckpt)]
    first = subprocess.Popen(
        [*serve, "--grpc-port", "-1", "--zmq-port", str(port), "--max-wait-ms", "0"],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    later = subprocess.Popen(
        [sys.executable, "-c", LATER, str(ckpt), str(port)],
        env=ENV,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    run = None
    try:
        _wait_for(first.stderr, "ZeroMQ listening")
        _wait_for(later.stdout, "loaded")
        run = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tacforcing.client.cli",
                "run",
                "--task",
                "lift_can",
                "--server",
                f"127.0.0.1:{port}",
                "--transport",
                "zmq",
                "--episodes",
                "1",
                "--max-steps",
                "240",
                "--realtime",
                "--rt-priority",
                "10",
                "--image-size",
                str(IMAGE),
                "--budget",
                "1.0",
                "--timeout",
                "0.5",
                "--json",
                str(out),
            ],
            env=ENV,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        _wait_for(first.stderr, "session opened")
        time.sleep(1.0)  # a few blocks into the episode
        first.send_signal(signal.SIGKILL)
        first.wait(30)
        time.sleep(0.5)  # the robot holds meanwhile
        later.stdin.write("go\n")
        later.stdin.flush()
        _wait_for(later.stdout, "serving")
        printed, _ = run.communicate(timeout=300)
        assert run.returncode == 0, printed
        print(printed)
    finally:
        for proc in (first, run):
            if proc is not None and proc.poll() is None:
                proc.kill()
        if later.poll() is None:
            later.stdin.write("stop\n")
            later.stdin.flush()
            later.wait(60)
    episode = json.loads(out.read_text())["per_episode"][0]
    print("max command gap", episode["max_command_gap_ms"], "ms; holds", episode["hold_ticks"])
    assert episode["faults"] and episode["hold_ticks"] > 0 and episode["aborted"] is None
    # The hold starts on the next tick and goes on through the reconnect: before that fix the loop
    # sent nothing for 0.34-1.0 s. With the loop's thread under SCHED_FIFO (--rt-priority) no gap
    # exceeds one 33 ms tick by more than this machine's noise: 33.36-33.38 ms run alone, up to
    # 36.8 ms in 3 of 8 full-suite runs, where the late gap's thread was neither preempted nor
    # page-faulted (max_command_gap_preemptions / _page_faults: 0 / 0), so the delay came from
    # outside the process (a virtual machine's host) or a GIL wait. Without the priority, a loaded machine's.
    tick_ms = 1e3 / 30
    bound = tick_ms + 5.0 if fifo_allowed() else 5 * tick_ms
    assert episode["max_command_gap_ms"] < bound, {k: v for k, v in episode.items() if "gap" in k}
    assert episode["reconnects"] >= 1
    assert episode["chunks_started"] >= 2 and episode["blocks_played"] >= 2  # blocks flow again


def _run_command(port: int, out: Path, episodes: int, max_steps: int) -> list[str]:
    return [
        *(sys.executable, "-m", "tacforcing.client.cli", "run", "--task", "lift_can"),
        *("--server", f"127.0.0.1:{port}", "--transport", "zmq", "--realtime"),
        *("--episodes", str(episodes), "--max-steps", str(max_steps), "--image-size", str(IMAGE)),
        *("--budget", "1.0", "--timeout", "0.5", "--json", str(out)),
    ]


def test_an_outage_longer_than_the_episode_ends_it_and_the_run_goes_on(sim_policy, tmp_path):
    # Before: the episode's steps ran out while holding, the run stopped ("server did not come
    # back", exit 4) although the server had come back, and episodes 2 and 3 never ran.
    ckpt = save_checkpoint(tmp_path / "ckpt", sim_policy.model, sim_policy.norm)
    port, out = _free_port(), tmp_path / "run.json"
    first = subprocess.Popen(
        [TACFORCING, "serve", "--checkpoint", str(ckpt), "--grpc-port", "-1", "--zmq-port", str(port)],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    later = subprocess.Popen(
        [sys.executable, "-c", LATER, str(ckpt), str(port)],
        env=ENV,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    run = None
    try:
        _wait_for(first.stderr, "ZeroMQ listening")
        _wait_for(later.stdout, "loaded")
        run = subprocess.Popen(
            _run_command(port, out, episodes=3, max_steps=90),
            env=ENV,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        _wait_for(first.stderr, "session opened")
        time.sleep(1.0)  # a few blocks into episode 0, whose 3 s end while the server is away
        first.send_signal(signal.SIGKILL)
        first.wait(30)
        _wait_for(run.stdout, "episode 0 seed 0")
        later.stdin.write("go\n")
        later.stdin.flush()
        _wait_for(later.stdout, "serving")
        printed, _ = run.communicate(timeout=300)
        print(printed)
    finally:
        for proc in (first, run):
            if proc is not None and proc.poll() is None:
                proc.kill()
        if later.poll() is None:
            later.stdin.write("stop\n")
            later.stdin.flush()
            later.wait(60)
    assert run.returncode == 3, printed  # every episode ran, one was cut short
    summary = json.loads(out.read_text())
    cut, back, last = summary["per_episode"]
    assert summary["episodes"] == 3 and summary["aborted"] == 1 and summary["interrupted"] == 0
    assert cut["aborted"].startswith("the episode ended while the server was unreachable"), cut["aborted"]
    assert cut["steps"] == 90 and cut["hold_ticks"] > 0 and cut["success"] is not True
    assert back["aborted"] is None and back["blocks_played"] >= 2 and back["steps"] == 90
    assert last["aborted"] is None and last["faults"] == {} and last["steps"] == 90


def test_sigterm_drains_a_real_server(sim_policy, tmp_path):
    from tacforcing.client.protocol.errors import PolicyError
    from tacforcing.client.protocol.messages import StartChunk
    from tacforcing.client.transports import open_transport
    from tacforcing.server.model import fake_observation

    ckpt = save_checkpoint(tmp_path / "ckpt", sim_policy.model, sim_policy.norm)
    ports = {"grpc": _free_port(), "zmq": _free_port()}
    server = subprocess.Popen(
        [
            TACFORCING,
            "serve",
            "--checkpoint",
            str(ckpt),
            "--grpc-port",
            str(ports["grpc"]),
            "--zmq-port",
            str(ports["zmq"]),
            "--drain-seconds",
            "3",
        ],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(server.stderr, "ZeroMQ listening")
        obs, touch = fake_observation(sim_policy.config, np.random.default_rng(0))
        start = StartChunk("", 1, obs["images"], obs["proprio"], "", touch, 1)
        wires = {name: open_transport(name, f"127.0.0.1:{port}") for name, port in ports.items()}
        live = {name: wire.start_chunk(start, 30.0) for name, wire in wires.items()}
        server.send_signal(signal.SIGTERM)
        _wait_for(server.stderr, "draining")
        for name, wire in wires.items():  # live sessions: served in the window
            block = live[name]
            for k in range(2, 4):
                block = wire.push_tactile(block.session_id, k, 1, touch, 30.0)
                assert block.block_index == k
            try:
                wire.start_chunk(start, 30.0)
                raise AssertionError("a new session was opened while draining")
            except PolicyError as exc:
                assert exc.code == "UNAVAILABLE"  # new ones go elsewhere
            wire.close()
        assert server.wait(120) == 0
    finally:
        if server.poll() is None:
            server.kill()
