"""``--log-format json``: every line the serving process writes is a JSON object, the libraries'
lines too (transformers' weight-loading bar was plain text), and no request dumps at DEBUG."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LOAD = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from tacforcing.server.serving.logs import configure_logging
configure_logging("DEBUG", "json")
from tests.vlm import write_tiny_vlm
from tacforcing.server.model.hf_context import load_backbone
load_backbone(write_tiny_vlm(Path(sys.argv[2])))
import logging
logging.getLogger("transformers").warning("a line of theirs")
"""


def test_loading_a_vlm_writes_json_lines_only(tmp_path):
    pytest.importorskip("transformers", reason="the vlm extra")
    out = subprocess.run(
        [sys.executable, "-c", LOAD, str(ROOT), str(tmp_path / "vlm")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    lines = [line for line in (out.stderr + out.stdout).splitlines() if line.strip()]
    parsed = [json.loads(line) for line in lines]  # raises on a line that is not JSON
    assert any(p["logger"].startswith("transformers") and p["msg"] == "a line of theirs" for p in parsed)
