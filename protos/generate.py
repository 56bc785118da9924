"""Regenerate the committed Python protocol code in client/protocol/ from protos/.

    python protos/generate.py          # needs grpcio-tools (the dev extra)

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
    return re.sub(r"^from tacforcing\.v1 import ", "from tacforcing.client.protocol import ", text, flags=re.M)


def main() -> int:
    from grpc_tools import protoc  # dev dependency only

    with tempfile.TemporaryDirectory() as tmp:
        args = ["protoc", f"-I{ROOT}", f"--python_out={tmp}", f"--pyi_out={tmp}", f"--grpc_python_out={tmp}"]
        if protoc.main(args + [str(ROOT / p) for p in PROTOS]) != 0:
            print("protoc failed", file=sys.stderr)
            return 1
        for proto in PROTOS:
            stem = Path(proto).with_suffix("")
            for suffix in SUFFIXES:
                src = Path(tmp) / f"{stem}{suffix}"
                dst = OUT / f"{stem.name}{suffix}"
                dst.write_text(_fix_imports(src.read_text()))
                print(f"wrote {dst.relative_to(ROOT.parent)}")
    shutil.rmtree(OUT / "__pycache__", ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
