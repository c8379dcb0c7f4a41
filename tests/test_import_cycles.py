"""No import cycles inside the packages: every ``import`` anywhere in a module counts (also
those inside functions), and so does ``importlib.import_module("literal")``."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dsbp_env", "planners", "agents")


def module_files() -> dict[str, Path]:
    """``{dotted module name: file}`` of every module of the packages."""
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _owner(name: str, modules: dict[str, Path]) -> str | None:
    """The module of ours that ``import name`` loads last (``a.b.C`` -> ``a.b``), if any."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imported_names(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module if is_package else module.rpartition(".")[0]
                for _ in range(node.level - 1):
                    package = package.rpartition(".")[0]
                base = f"{package}.{base}" if base else package
            names.update(f"{base}.{alias.name}" for alias in node.names)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add(node.args[0].value)
    return names


def import_graph() -> dict[str, set[str]]:
    """``{module: modules of ours it imports}``."""
    modules = module_files()
    graph = {}
    for module, path in modules.items():
        names = _imported_names(
            ast.parse(path.read_text("utf-8")), module, path.name == "__init__.py"
        )
        graph[module] = {o for n in names if (o := _owner(n, modules)) and o != module}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_packages_have_no_import_cycle() -> None:
    assert cycles(import_graph()) == []


def test_the_layers_import_one_way() -> None:
    graph = import_graph()
    upward = sorted(
        (m, d)
        for m, deps in graph.items()
        for d in deps
        if (m.startswith("dsbp_env") and not d.startswith("dsbp_env"))
        or (m.startswith("planners") and d.startswith("agents"))
    )
    assert upward == []


def test_the_checker_finds_a_function_level_cycle() -> None:
    a = ast.parse("def f():\n    from pkg.b import g\n")
    b = ast.parse("import pkg.a\n")
    modules = {"pkg.a": Path("a.py"), "pkg.b": Path("b.py")}
    graph = {
        "pkg.a": {_owner(n, modules) for n in _imported_names(a, "pkg.a", False)} - {None},
        "pkg.b": {_owner(n, modules) for n in _imported_names(b, "pkg.b", False)} - {None},
    }
    assert cycles(graph) == [["pkg.a", "pkg.b"]]
