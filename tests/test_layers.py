"""The package's layers point one way: no import cycle between its subpackages and modules.

Every import counts, also those inside functions (a lazy import is still a dependency). The root package
(`surfclass/__init__.py`, the public facade) is left out: lower layers read `__version__` from it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import surfclass

PACKAGE = Path(surfclass.__file__).resolve().parent


def unit_of(module: str) -> str | None:
    """The subpackage or top-level module a `surfclass.…` module belongs to (None for the root package)."""
    parts = module.split(".")
    return parts[1] if parts[0] == "surfclass" and len(parts) > 1 else None


def import_graph() -> dict[str, set[str]]:
    """unit -> the other units it imports."""
    graph: dict[str, set[str]] = {}
    units = {path.stem for path in PACKAGE.iterdir() if path.suffix == ".py" or (path / "__init__.py").is_file()}
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(relative.parts[:-1] if relative.name == "__init__" else relative.parts)
        source = unit_of(module)
        if source is None:
            continue
        targets = graph.setdefault(source, set())
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            for name in names:
                target = unit_of(name)
                if target in units and target != source:
                    targets.add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a list of units (first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1 = on the current path, 2 = finished
    path: list[str] = []

    def visit(unit: str) -> list[str] | None:
        state[unit] = 1
        path.append(unit)
        for target in sorted(graph.get(unit, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[unit] = 2
        return None

    for unit in sorted(graph):
        if unit not in state and (cycle := visit(unit)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle_and_accepts_layers():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_between_subpackages():
    graph = import_graph()
    assert {"datasets", "models", "training", "inference", "baselines"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_raw_channel_inference_holds_no_per_dataset_code():
    """Each loader declares its input plan: inference/features.py imports no dataset's own module."""
    path = PACKAGE / "inference" / "features.py"
    imported = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            imported += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            imported += [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
    forbidden = ("surfclass.datasets.sources", "surfclass.datasets.spec")
    found = [name for name in imported if name in forbidden or name.startswith(tuple(f"{f}." for f in forbidden))]
    assert found == [], f"inference/features.py imports {', '.join(found)}"
