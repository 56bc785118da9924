"""Regenerate the committed Python protocol code in client/protocol/ from protos/.

    python protos/generate.py          # needs grpcio-tools (the dev extra)
    python protos/generate.py --check  # CI: fail when the committed files differ from a fresh run

protoc writes ``tacforcing/v1/policy_pb2*.py`` laid out like the .proto path; we move the files to
``client/protocol/`` and rewrite their imports so they load as ``tacforcing.client.protocol.*``
(the descriptor keeps its proto name ``tacforcing/v1/policy.proto``, which is what reflection shows).
"""

from __future__ import annotations

import re
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = ROOT.parent / "client" / "protocol"
PROTOS = ["tacforcing/v1/policy.proto"]
SUFFIXES = ("_pb2.py", "_pb2.pyi", "_pb2_grpc.py")


def _fix_imports(text: str) -> str:
    # `from tacforcing.v1 import policy_pb2 as ...` -> `from tacforcing.client.protocol import ...`
    return re.sub(
        r"^from tacforcing\.v1 import ", "from tacforcing.client.protocol import ", text, flags=re.M
    )


def _generate(tmp: str) -> dict[Path, str]:
    """protoc's output for every proto: destination path -> text (imports rewritten)."""
    from grpc_tools import protoc  # dev dependency only

    args = ["protoc", f"-I{ROOT}", f"--python_out={tmp}", f"--pyi_out={tmp}", f"--grpc_python_out={tmp}"]
    if protoc.main(args + [str(ROOT / p) for p in PROTOS]) != 0:
        raise SystemExit("protoc failed")
    out = {}
    for proto in PROTOS:
        stem = Path(proto).with_suffix("")
        for suffix in SUFFIXES:
            out[OUT / f"{stem.name}{suffix}"] = _fix_imports((Path(tmp) / f"{stem}{suffix}").read_text())
    return out


def main(argv: list[str] | None = None) -> int:
    check = "--check" in (sys.argv[1:] if argv is None else argv)
    with tempfile.TemporaryDirectory() as tmp:
        files = _generate(tmp)
    if check:
        stale = [p for p, text in files.items() if not p.exists() or p.read_text() != text]
        for path in stale:
            print(f"stale: {path.relative_to(ROOT.parent)} (run python protos/generate.py)", file=sys.stderr)
        return 1 if stale else 0
    for path, text in files.items():
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT.parent)}")
    shutil.rmtree(OUT / "__pycache__", ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
