"""A command body for tests/test_threads.py: prints what torch and OpenMP were given."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class ProbeOptions:
    torch_threads: int = 0


def report(opts: ProbeOptions) -> int:
    import torch

    print(json.dumps({"torch": torch.get_num_threads(), "wait": os.environ.get("OMP_WAIT_POLICY")}))
    return 0
