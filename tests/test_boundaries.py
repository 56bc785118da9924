"""Import directions: the robot client stays light; the CLI's help needs no heavy module."""

import ast
import subprocess
import sys
from pathlib import Path

HEAVY = ("torch", "mujoco", "rerun", "cv2")


def modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split())


def test_client_imports_no_heavy_module():
    loaded = modules_after("import tacforcing.client, tacforcing.client.cli")
    assert not [m for m in HEAVY if m in loaded]
    assert not [m for m in loaded if m.startswith(("tacforcing.server", "tacforcing.sim"))]


def test_cli_help_is_light_and_lists_commands():
    code = "import sys\nfrom tacforcing.client.cli import build_parser\nbuild_parser().format_help()"
    loaded = modules_after(code)
    assert not [m for m in HEAVY if m in loaded]
    out = subprocess.run(
        [sys.executable, "-m", "tacforcing.client.cli", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0 and "bench" in out.stdout


def test_model_package_does_not_import_serving_or_training():
    loaded = modules_after("import tacforcing.server.model")
    assert not [
        m for m in loaded if m.startswith(("tacforcing.server.serving", "tacforcing.server.training"))
    ]


# ---------------------------------------------------------------- the import graph, read from the source
# Every import statement counts, the ones inside functions too (a lazy import is still a dependency).
ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"client": "tacforcing.client", "server": "tacforcing.server", "sim_robot": "tacforcing.sim"}
GENERATED = ("_pb2.py", "_pb2_grpc.py")


def _modules() -> dict[str, Path]:
    found = {}
    for folder, package in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            if path.name.endswith(GENERATED):
                continue
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            found[".".join([package, *parts[: -1 if parts[-1] == "__init__" else None]])] = path
    return found


MODULES = _modules()


def _named(node: ast.AST, package: str) -> set[str]:
    """The dotted names one import statement asks for (relative imports resolved)."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names}
    if not isinstance(node, ast.ImportFrom):
        return set()
    base = node.module or ""
    if node.level:
        parts = package.split(".")
        base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
    return {f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names}


def imports_of(module: str) -> set[str]:
    """Our modules that ``module`` imports (a name inside a module counts as that module)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        for name in _named(node, package):
            while name and name not in MODULES:
                name = name.rpartition(".")[0]
            if name and name != module:
                out.add(name)
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def _edges(source: str, *targets: str) -> list[tuple[str, str]]:
    return sorted(
        (m, i) for m, deps in GRAPH.items() if m.startswith(source) for i in deps if i.startswith(targets)
    )


def test_the_graph_sees_lazy_and_relative_imports():
    assert "tacforcing.server.serving.rerun_writer" in GRAPH["tacforcing.server.serving.app"]  # in a method
    assert "tacforcing.client.robots.base" in GRAPH["tacforcing.sim.robot"]


def test_one_direction_between_client_simulator_and_server():
    """The client imports neither; the simulator may use the client's small types, never the server."""
    assert _edges("tacforcing.client", "tacforcing.sim", "tacforcing.server") == []
    assert _edges("tacforcing.sim", "tacforcing.server") == []


def test_the_model_imports_neither_training_serving_nor_the_simulator():
    server = "tacforcing.server."
    others = tuple(server + p for p in ("training", "serving", "evaluation", "benchmarks", "commands"))
    assert _edges(server + "model", *others, "tacforcing.sim") == []
    assert _edges(server + "serving", server + "training") == []
    assert _edges(server + "training", server + "serving") == []


def test_no_import_circles():
    """No two modules reach each other through imports (Tarjan's strongly connected components)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = stack[stack.index(v) :]
            del stack[stack.index(v) :]
            if len(component) > 1:
                circles.append(sorted(component))

    for module in GRAPH:
        if module not in index:
            visit(module)
    assert circles == []


def test_the_library_never_imports_the_experiment_record():
    assert [m for m, deps in GRAPH.items() if any(d.startswith("experiments") for d in deps)] == []
    imported = {
        name
        for path in MODULES.values()
        for node in ast.walk(ast.parse(path.read_text()))
        for name in _named(node, "")
    }
    assert not [n for n in imported if n.split(".")[0] in ("experiments", "results")]
