"""The library's layering, read from the source: ``collabot/`` never reaches up to the orchestration
layers, and its packages import one another in one direction only (the order is written in
``collabot/__init__.py``)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
LIBRARY = ROOT / "collabot"
UPPER_LAYERS = ("tasks", "flows", "prefect")
MAX_MODULE_LINES = 500


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, module: str) -> set[str]:
    """Every module the source file of ``module`` imports, at the top or inside a function (a lazy
    import is still a dependency)."""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                names.add(".".join([*base, node.module] if node.module else base))
            else:
                names.add(node.module or "")
    return names


def package_of(module: str) -> str:
    """``collabot.planning.ik`` → ``collabot.planning``; a top-level module is its own package."""
    return ".".join(module.split(".")[:2])


def package_graph(sources: dict[str, set[str]]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    for module, imports in sources.items():
        for target in imports:
            if target.split(".")[0] == "collabot" and target != "collabot":
                a, b = package_of(module), package_of(target)
                if a != b and a != "collabot":
                    graph[a].add(b)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path that returns to its start, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


@pytest.fixture(scope="module")
def sources() -> dict[str, set[str]]:
    return {module_name(path): imported_modules(path, module_name(path)) for path in LIBRARY.rglob("*.py")}


def test_the_library_imports_nothing_from_the_orchestration_layers(sources):
    upward = sorted(f"{module} imports {target}" for module, imports in sources.items() for target in imports
                    if target.split(".")[0] in UPPER_LAYERS)
    assert not upward, "\n".join(upward)


def test_the_library_packages_import_each_other_without_a_cycle(sources):
    cycle = find_cycle(package_graph(sources))
    assert cycle is None, " → ".join(cycle)


def test_the_cycle_finder_sees_a_cycle_and_a_lazy_relative_import(tmp_path):
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from ..sim import env\n    import prefect\n")
    assert imported_modules(probe, "collabot.planning.probe") == {"collabot.sim", "prefect"}


def test_no_library_module_is_longer_than_the_limit():
    long = sorted(f"{path.relative_to(ROOT)}: {n} lines" for path in LIBRARY.rglob("*.py")
                  if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES)
    assert not long, "\n".join(long)
