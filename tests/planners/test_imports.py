"""No import cycle among the modules of planners, slung_env and agents.

A static check of the import graph, read with `ast` from the sources (nothing is imported):
the imports that run when a module is imported (module level and class bodies; not those in
functions, nor under `if TYPE_CHECKING:`), with `from x import y` resolved to the module x.y
when there is one, else to x (y is then a name that x's own code defines).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("planners", "slung_env", "agents")


def project_modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of PACKAGES."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def import_time_statements(body: list[ast.stmt]) -> Iterator[ast.Import | ast.ImportFrom]:
    """The import statements of `body` that run when it runs (not in functions)."""
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        elif isinstance(node, ast.If) and _is_type_checking(node.test):
            yield from import_time_statements(node.orelse)
        else:
            for field in ("body", "orelse", "finalbody", "handlers", "cases"):
                for child in getattr(node, field, ()):
                    if isinstance(child, ast.stmt):
                        yield from import_time_statements([child])
                    elif hasattr(child, "body"):  # except handlers, match cases
                        yield from import_time_statements(child.body)


def _deepest_module(name: str, modules: dict[str, Path]) -> str | None:
    """`name` or its longest prefix that is a project module (None outside the project)."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in modules:
            return candidate
    return None


def imported_modules(module: str, modules: dict[str, Path]) -> set[str]:
    """The project modules that importing `module` imports directly."""
    path = modules[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    targets: set[str] = set()
    for node in import_time_statements(ast.parse(path.read_text(encoding="utf-8")).body):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            names = []
            for alias in node.names:
                submodule = f"{source}.{alias.name}"
                names.append(submodule if submodule in modules else source)
        targets.update(t for t in (_deepest_module(n, modules) for n in names) if t)
    targets.discard(module)
    return targets


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def test_the_graph_sees_the_imports():
    modules = project_modules()
    assert {"planners.discretization", "slung_env.evaluation.report", "agents"} <= set(modules)
    graph = {m: imported_modules(m, modules) for m in modules}
    assert "planners.numdiff" in graph["planners.discretization"]
    assert "slung_env.evaluation.store" in graph["slung_env.evaluation.report"]
    # a module-level `from package import name` is an edge to the package
    assert "slung_env.evaluation.figures" in graph["agents.compare"]
    # an import inside a function is not an import-time edge
    assert "agents.distilled" not in graph["agents.compare"]
    assert "slung_env.evaluation.runner" in graph["agents.compare"]


def test_relative_imports_and_names_resolve_to_modules(tmp_path):
    files = {
        "pkg/__init__.py": "from . import a\n",
        "pkg/a.py": "from .b import VALUE\nimport numpy\n",
        "pkg/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import a\n"
        "VALUE = 1\ndef later():\n    from pkg import a\n",
    }
    modules = {}
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        modules[name.removesuffix(".py").removesuffix("/__init__").replace("/", ".")] = path
    graph = {m: imported_modules(m, modules) for m in modules}
    assert graph == {"pkg": {"pkg.a"}, "pkg.a": {"pkg.b"}, "pkg.b": set()}
    modules["pkg.b"].write_text("from pkg.a import *\n")
    graph = {m: imported_modules(m, modules) for m in modules}
    assert import_cycles(graph) == [["pkg.a", "pkg.b"]]


def test_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle():
    modules = project_modules()
    graph = {m: imported_modules(m, modules) for m in modules}
    cycles = import_cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)
