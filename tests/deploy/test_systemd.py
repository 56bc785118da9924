"""deploy/tacforcing-server.service: consistent paths, a command that exists, a tight sandbox."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from tests.deploy.helpers import DEPLOY, runs_help

UNIT = DEPLOY / "tacforcing-server.service"


def settings() -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for line in UNIT.read_text().splitlines():
        if "=" in line and not line.startswith("#"):
            key, value = line.split("=", 1)
            found.setdefault(key, []).append(value)
    return found


def test_state_directory_is_not_also_read_only():
    s = settings()
    state = {f"/var/lib/{d}" for d in s["StateDirectory"]}
    read_only = {p.lstrip("-") for v in s.get("ReadOnlyPaths", []) for p in v.split()}
    assert not state & read_only


def test_exec_start_flags_exist():
    exec_start = settings()["ExecStart"][0].split()
    assert exec_start[0].endswith("/tacforcing") and exec_start[1] == "serve"
    shown = runs_help(["tacforcing", "serve"])
    assert all(f in shown for f in exec_start if f.startswith("--"))


def test_readme_creates_the_settings_folder_before_writing_to_it():
    readme = (DEPLOY / "README.md").read_text()
    assert readme.index("install -d") < readme.index("tee /etc/tacforcing/server.env")


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_systemd_analyze_rates_the_sandbox_ok():
    out = subprocess.run(
        ["systemd-analyze", "security", "--offline=yes", str(UNIT)], capture_output=True, text=True
    )
    m = re.search(r"Overall exposure level for \S+: ([\d.]+)", out.stdout + out.stderr)
    if m is None:
        pytest.skip(f"this systemd-analyze cannot rate a unit file offline: {out.stderr.strip()[:200]}")
    assert float(m.group(1)) <= 3.0
