"""Files shipped with the server package: the small demo checkpoint (see its meta.json)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def demo_checkpoint() -> Path:
    """The checkpoint trained by our own `tacforcing train` on simulator demonstrations (2.4 MB)."""
    return Path(str(resources.files(__name__) / "demo_checkpoint"))
