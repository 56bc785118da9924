"""The client stays light: no torch, MuJoCo, Rerun, OpenCV or server/simulator code until asked for."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("torch", "mujoco", "rerun", "cv2", "gymnasium")
MODULES = (
    "api",
    "policy_client",
    "connection",
    "grpc_transport",
    "zmq_transport",
    "loop",
    "safety",
    "stats",
    "compat",
    "images",
    "run_main",
    "robots",
    "robots.hardware_template",
    "viz",
)


def loaded_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return set(out.stdout.split())


def test_every_client_module_imports_light():
    code = "\n".join(f"import tacforcing.client.{m}" for m in MODULES)
    code += "\nfrom tacforcing.client import PolicyClient, run_episode, PolicyTransport, Block, ServerInfo"
    loaded = loaded_after(code)
    assert not [m for m in HEAVY if m in loaded]
    assert not [m for m in loaded if m.startswith(("tacforcing.server", "tacforcing.sim"))]


def test_package_import_is_minimal():
    loaded = loaded_after("import tacforcing.client")
    assert not [m for m in ("grpc", "zmq", *HEAVY) if m in loaded]
