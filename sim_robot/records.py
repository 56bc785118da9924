"""The per-task record loop the simulator's study commands share (expert_eval, touch_study, leak_probe)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from tacforcing.sim.registry import TASKS
from tacforcing.sim.spec import SIMULATOR_VERSION


def record_tasks(
    task: str, make: Callable[[str], dict[str, Any]], json_path: str | None
) -> list[dict[str, Any]]:
    """One record per task (`task` or every task for "all"), each printed as a JSON line when it is
    done; the list written to `json_path` at the end. Each names the simulator version it measured."""
    records = []
    for name in TASKS if task == "all" else [task]:
        records.append({**make(name), "simulator": SIMULATOR_VERSION})
        print(json.dumps(records[-1]), flush=True)
    if json_path:
        with open(json_path, "w") as f:
            json.dump(records, f, indent=1)
    return records
