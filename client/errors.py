"""Mistakes a person can fix: the ``tacforcing`` command prints their one-line message and exits 2.

Light (standard library only): the simulator, the server and the client raise them alike.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path

USAGE_EXIT = 2  # argparse's own exit status for a bad command line

# The extra of pyproject.toml that brings each optional top-level module.
EXTRAS = {
    "torch": "server",
    "safetensors": "server",
    "grpc_health": "server",
    "grpc_reflection": "server",
    "prometheus_client": "server",
    "mujoco": "sim",
    "gymnasium": "sim",
    "cv2": "jpeg",
    "rerun": "viz",
    "pyarrow": "lerobot",
    "pytest": "dev",
    "yaml": "dev",
}


class UsageError(ValueError):
    """A wrong flag, name or path: its message says what to do instead, in one line."""


def closest(name: str, choices: Iterable[str]) -> str | None:
    """The closest of ``choices`` to ``name`` (``-`` and ``_`` and case alike), or None."""
    by_form = {c.replace("-", "_").lower(): c for c in choices}
    close = difflib.get_close_matches(name.replace("-", "_").lower(), list(by_form), n=1, cutoff=0.6)
    return by_form[close[0]] if close else None


def unknown_name(kind: str, name: str, choices: Iterable[str], extra: str = "") -> UsageError:
    """``unknown task 'lift-can': did you mean 'lift_can'? (choose from …)``."""
    options = sorted(choices)
    guess = closest(name, options)
    hint = f": did you mean {guess!r}?" if guess else ""
    listed = ", ".join(options) + (f" or {extra}" if extra else "")
    return UsageError(f"unknown {kind} {name!r}{hint} (choose from {listed})")


def missing_path(kind: str, path: str | Path) -> UsageError:
    """``no such checkpoint folder 'runs/x/chekpoint': did you mean 'runs/x/checkpoint'?``."""
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        return UsageError(f"no such {kind} {str(path)!r}: {str(parent)!r} does not exist either")
    guess = closest(path.name, (p.name for p in parent.iterdir()))
    hint = f" did you mean {str(parent / guess)!r}?" if guess else f" nothing like it in {str(parent)!r}"
    return UsageError(f"no such {kind} {str(path)!r}:{hint}")


def extra_for(module: str | None) -> str | None:
    """The extra that installs ``module`` (a top-level name, e.g. from ModuleNotFoundError.name)."""
    return EXTRAS.get((module or "").split(".")[0])
