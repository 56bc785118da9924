"""The generated pages (docs/results.md, docs/benchmarks.md, the README's summary) are what the
committed result files give, and the splice replaces only what lies between its markers."""

from __future__ import annotations

import subprocess

import pytest

from experiments.pages import SUMMARY_END, SUMMARY_START, splice, stale
from experiments.record import ROOT, dated


def _shallow() -> bool:
    out = subprocess.run(
        ["git", "rev-parse", "--is-shallow-repository"], cwd=ROOT, capture_output=True, text=True
    )
    return out.stdout.strip() != "false"


@pytest.mark.skipif(_shallow(), reason="a result file's date is its commit's: needs the full history")
def test_generated_pages_match_the_committed_results():
    changed = stale()
    assert not changed, f"regenerate with `python -m experiments.pages`: {sorted(changed)}"


def test_splice_replaces_between_the_markers_and_refuses_a_text_without_them():
    text = f"intro\n{SUMMARY_START}- old\n{SUMMARY_END}\nafter\n"
    assert splice(text, "- new\n") == f"intro\n{SUMMARY_START}- new\n{SUMMARY_END}\nafter\n"
    with pytest.raises(SystemExit, match="markers"):
        splice("no markers\n", "- new\n")


def test_a_result_is_named_with_its_date():
    named = dated(ROOT / "results" / "bench_serve.json")
    assert named.startswith("`results/bench_serve.json` (") and named != "`results/bench_serve.json` ()"
