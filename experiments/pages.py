"""Write the generated documentation pages from the committed result files.

python -m experiments.pages            # docs/results.md, docs/benchmarks.md, docs/testbed.md, README's summary
python -m experiments.pages --check    # exit 1 if any of them differs from what the files give
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from experiments import bench_page, results_page, testbed_page
from experiments.record import ROOT

SUMMARY_START = "<!-- results summary: python -m experiments.pages -->\n"
SUMMARY_END = "<!-- end of results summary -->"


def splice(text: str, block: str, start: str = SUMMARY_START, end: str = SUMMARY_END) -> str:
    """``text`` with what lies between the two markers replaced by ``block`` (a text without both
    markers is refused, not rewritten)."""
    if start not in text or end not in text:
        raise SystemExit(f"the markers {start.strip()!r} … {end!r} are missing")
    i = text.index(start) + len(start)
    return text[:i] + block + text[text.index(end, i) :]


def readme(current: str) -> str:
    return splice(current, "\n".join(results_page.summary_lines()) + "\n")


PAGES: dict[str, Callable[[str], str]] = {
    "docs/results.md": lambda _: results_page.page(),
    "docs/benchmarks.md": lambda _: bench_page.page(),
    "docs/testbed.md": lambda _: testbed_page.page(),
    "README.md": readme,
}


def stale(root: Path = ROOT) -> dict[str, str]:
    """Page -> its regenerated text, for every page that differs from the file."""
    out = {}
    for name, make in PAGES.items():
        path = root / name
        current = path.read_text() if path.exists() else ""
        fresh = make(current)
        if fresh != current:
            out[name] = fresh
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="only report stale pages (exit 1)")
    args = parser.parse_args(argv)
    changed = stale()
    if args.check:
        if changed:
            sys.exit("stale, regenerate with `python -m experiments.pages`: " + ", ".join(changed))
        return
    for name, text in changed.items():
        (ROOT / name).write_text(text)
        print(f"wrote {name}")


if __name__ == "__main__":
    main()
