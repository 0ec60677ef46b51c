"""The package's architecture as a test: no import cycles, and no module imports a layer above
its own (errors ← circuit ← analysis ← mechanics ← output ← cli; ``_lazy`` and ``inputs`` sit
beside errors).

Every import is read from the source with ``ast`` — module-level and function-level (lazy)
imports alike; only imports under ``if TYPE_CHECKING:`` are left out, since they never run.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "analyzer"

#: the layers, lowest first; ``analyzer/__init__.py`` and ``__main__`` are the facade above all
LAYERS = ["errors", "circuit", "analysis", "mechanics", "output", "cli"]


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _type_checking_block(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and (
        (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
        or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING"))


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The analyzer modules ``name`` imports (resolved to modules, not names)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if _type_checking_block(child):
                for sub in child.orelse:
                    visit(sub)
                continue
            if isinstance(child, ast.Import):
                for alias in child.names:
                    if alias.name.split(".")[0] == "analyzer":
                        found.add(alias.name)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    anchor = base[: len(base) - (child.level - 1)]
                    target = ".".join(anchor + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                if target.split(".")[0] != "analyzer":
                    continue
                for alias in child.names:  # "from .pkg import module" imports the module
                    sub = f"{target}.{alias.name}"
                    found.add(sub if sub in known else target)
            visit(child)

    visit(tree)
    return {m for m in found if m in known and m != name}


def layer(name: str) -> int | None:
    parts = name.split(".")
    if len(parts) < 2 or name == "analyzer.__main__":
        return None  # the facade
    top = parts[1]
    if top in ("_lazy", "inputs"):
        # beside errors: the lazy-names helper every package __init__ uses, and the input
        # guards that the netlist reader (circuit) and the model file reader (mechanics) share
        return 0
    return LAYERS.index(top) if top in LAYERS else None


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports_of(name, path, known) for name, path in mods.items()}


def test_every_module_is_in_a_layer():
    for name in modules():
        assert layer(name) is not None or name in ("analyzer", "analyzer.__main__"), name


def test_no_module_imports_a_higher_layer(graph):
    bad = [(a, b) for a, deps in graph.items() for b in deps
           if layer(a) is not None and layer(b) is not None and layer(b) > layer(a)]
    assert bad == [], "imports of a higher layer: " + ", ".join(f"{a} -> {b}" for a, b in bad)


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every back edge of a depth-first search, as the cycle it closes. A module may
    import its own package's ``__init__`` (that is the package, not a cycle)."""
    def deps(a: str) -> set[str]:
        return {b for b in graph.get(a, ()) if not a.startswith(b + ".")}

    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def dfs(a: str) -> None:
        state[a] = 1
        stack.append(a)
        for b in sorted(deps(a)):
            if state.get(b) == 1:
                cycles.append(stack[stack.index(b):] + [b])
            elif b not in state:
                dfs(b)
        stack.pop()
        state[a] = 2

    for a in sorted(graph):
        if a not in state:
            dfs(a)
    return cycles


def test_no_import_cycles(graph):
    cycles = find_cycles(graph)
    assert cycles == [], "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_cycles():
    g = {"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": {"p.a"}, "p.d": {"p"}, "p.d.e": {"p.d"}}
    assert find_cycles(g) == [["p.a", "p.b", "p.c", "p.a"]]


def test_the_checker_sees_lazy_imports():
    """A function-level import counts (the old circuit -> sweep -> circuit cycle was lazy)."""
    mods = modules()
    deps = imports_of("analyzer.analysis.sweep", mods["analyzer.analysis.sweep"], set(mods))
    assert "analyzer.analysis.reciprocal" in deps  # imported inside sweep_voltages


def test_no_module_is_over_700_lines():
    """One idea per module: a module past ~600 lines is usually two (a soft guide, a hard cap)."""
    long = {name: n for name, p in modules().items()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 700}
    assert long == {}, long
