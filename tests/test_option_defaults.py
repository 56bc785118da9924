"""No default is written twice: two option dataclasses never restate the same literal for a field of
the same name (import the one definition instead). Read from the source, so a copied literal shows
even where the values agree today."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OPTION_MODULES = (
    *sorted(ROOT.glob("client/*options.py")),
    *sorted(ROOT.glob("server/**/options.py")),
    ROOT / "server/fields.py",
    ROOT / "client/transports.py",
    ROOT / "sim_robot/commands.py",
)
# Same name, same literal, different concepts (each says why it is not one default).
DIFFERENT_CONCEPTS = {
    "seed": "train's RNG seed and the first episode seed of run/collect: unrelated numbers that start at 0",
}


def _is_dataclass(node: ast.ClassDef) -> bool:
    names = [d.func if isinstance(d, ast.Call) else d for d in node.decorator_list]
    return any(isinstance(n, ast.Name) and n.id == "dataclass" for n in names)


def _literal(value: ast.expr | None) -> object:
    """The literal default of a field (``x = 3`` or ``x = field(default=3, …)``), else None."""
    if isinstance(value, ast.Call) and getattr(value.func, "id", "") == "field":
        value = next((k.value for k in value.keywords if k.arg == "default"), None)
    if isinstance(value, ast.Constant) and value.value is not None and not isinstance(value.value, bool):
        return value.value
    return None


def literal_defaults() -> dict[tuple[str, object], list[str]]:
    """(field name, literal) -> where it is written, over every option dataclass."""
    where: dict[tuple[str, object], list[str]] = defaultdict(list)
    for path in OPTION_MODULES:
        for cls in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(cls, ast.ClassDef) and _is_dataclass(cls)):
                continue
            for stmt in cls.body:
                named = isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)
                if named and (value := _literal(stmt.value)) is not None:
                    where[(stmt.target.id, value)].append(f"{path.relative_to(ROOT)}:{cls.name}")
    return where


def test_the_scan_sees_the_option_classes():
    found = {loc.split(":")[1] for locs in literal_defaults().values() for loc in locs}
    assert {"TrainOptions", "RunOptions", "EvalOptions", "DemoOptions", "BenchTrainOptions"} <= found


def test_no_default_literal_is_restated():
    repeated = {
        key: locs
        for key, locs in literal_defaults().items()
        if len(locs) > 1 and key[0] not in DIFFERENT_CONCEPTS
    }
    assert not repeated, "import the one definition instead of restating it"


def test_the_default_model_is_shaped_like_the_simulated_robot():
    """The model may not import the simulator, so its observation defaults are a second statement of
    the simulator's spec: the sim-shaped config (built from the spec) may differ from them only in
    the instruction limit, which it sizes from the tasks."""
    import dataclasses

    from tacforcing.server.model import ModelConfig
    from tacforcing.server.serving.random_init import sim_robot_config

    default, sim = dataclasses.asdict(ModelConfig()), dataclasses.asdict(sim_robot_config("default"))
    assert {name for name in default if default[name] != sim[name]} <= {"max_instruction_bytes"}
