"""The repository speaks of the product, not of how it was built: no numbered work sessions, machines
of the builders, run ids, issue numbers, waves, helpers or paths outside the repository in any
tracked text file. A policy server's session is the product's own word and stays."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (name, pattern): each names a kind of process talk. Case-sensitive where the lower-case form is a
# common word ("vm" in a variable, "t1000").
FORBIDDEN = [
    (
        "numbered session",
        re.compile(r"(?<![-_])\bsessions? ?#?\d+\b(?![.,]\d)(?!\s*(?:sessions|robots|ms|µs|s)\b)", re.I),
    ),
    ("virtual machine", re.compile(r"\bVMs?\b")),
    ("run id", re.compile(r"\bT\d{4}\b")),
    ("issue number", re.compile(r"\b(?:issues?|PR) ?#?\d+|\bissue-\d+", re.I)),
    ("wave", re.compile(r"\bwaves?\b|\bwave-\d", re.I)),
    # tests' ``helpers.py`` modules are code, not people: a dotted or file name is allowed
    ("helper", re.compile(r"(?<![./])\bhelpers?\b(?!\.py)", re.I)),
    ("agent", re.compile(r"\bagents?\b", re.I)),
    ("lent machine", re.compile(r"\blent\b", re.I)),
    ("path outside the repository", re.compile(r"/wor[k]/|/notes/")),
    ("private note", re.compile(r"not shipped|closing note|declared blocked", re.I)),
]
# /tmp/ is a real path on a deployed box (nginx's pid file) and in tests; in prose it is a builder's.
TMP_IN_PROSE = re.compile(r"/tmp/")

# Files whose text is not ours to word (vendored or binary-like) and this test itself.
SKIP_SUFFIXES = {".json", ".jsonl", ".npz", ".png", ".safetensors", ".pt", ".pyi"}
SKIP_FILES = {"tests/test_process_words.py"}
SKIP_GENERATED = re.compile(r"_pb2(_grpc)?\.py$")

# (path, text on the line) pairs that use a listed word for the product itself.
ALLOWED: set[tuple[str, str]] = set()


def tracked_text_files() -> list[Path]:
    names = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, text=True
    ).stdout.split("\0")
    files = []
    for name in filter(None, names):
        path = ROOT / name
        if name in SKIP_FILES or path.suffix in SKIP_SUFFIXES or SKIP_GENERATED.search(name):
            continue
        if path.is_file() and not path.is_symlink():
            files.append(path)
    return files


def findings(path: Path) -> list[str]:
    """``path:line: kind: text`` for every forbidden word in one file (none for binary files)."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return []
    rel = path.relative_to(ROOT).as_posix()
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        kinds = [kind for kind, pattern in FORBIDDEN if pattern.search(line)]
        if path.suffix == ".md" and TMP_IN_PROSE.search(line):
            kinds.append("temporary path in prose")
        if kinds and not any(p == rel and s in line for p, s in ALLOWED):
            found.append(f"{rel}:{number}: {', '.join(kinds)}: {line.strip()[:120]}")
    return found


def test_no_process_words_in_tracked_text() -> None:
    found = [f for path in tracked_text_files() for f in findings(path)]
    assert not found, "process words in the tree:\n" + "\n".join(found)


def test_each_pattern_catches_its_kind() -> None:
    """The patterns are not vacuous: each kind is found in a sample line, a product use is not."""
    samples = {
        "numbered session": "measured in " + "session" + " 8's run",  # split: this file is tracked text too
        "virtual machine": "on a slower " + "V" + "M",
        "run id": "run " + "T" + "1424" + " read 0",
        "issue number": "see issue 14",
        "wave": "the " + "wave" + "-1" + " simulator",
        "helper": "a helper found it",
        "agent": "the agent wrote",
        "lent machine": "no GPU was lent",
        "path outside the repository": "/" + "work/notes/probe.py",
        "private note": "a probe, not shipped",
    }
    for kind, pattern in FORBIDDEN:
        assert pattern.search(samples[kind]), kind
    product = "a session's blocks; 16 sessions; from tests.serving.helpers import Wire; helpers.py"
    assert not any(pattern.search(product) for _, pattern in FORBIDDEN)
