"""The layering rules of the source tree (issue 13; docs/architecture.md).

The import graph is read from the sources with :mod:`ast` (every ``import``, also those
inside functions, which run later but still make the dependency), so the checks cost no
import and see imports that a test run would not reach.
"""
from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("highfidelity", "surrogate", "reliability")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports (``from pkg import mod`` counts as ``pkg.mod``
    where that is a module)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = ".".join(base[:len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            targets = [f"{stem}.{a.name}" for a in node.names] + [stem]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _is_cli(mod: str) -> bool:
    return ".cli" in f".{mod}" and mod.split(".")[1:2] == ["cli"]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _without_parents(graph):
    """A package's ``__init__`` re-exporting its modules is not a dependency of them: drop
    the edges from a package to its own submodules (``highfidelity`` -> ``highfidelity.api``
    is the lazy public API, not a layer)."""
    return {v: {w for w in ws if not w.startswith(v + ".")} for v, ws in graph.items()}


def test_the_module_graph_has_no_cycle():
    assert _cycles(_without_parents(GRAPH)) == []


def _node(module: str) -> str:
    """A module's node in the package graph: its subpackage (``highfidelity.solver``), or the
    module itself at a package's top (``highfidelity.params``, ``surrogate.model``)."""
    return ".".join(module.split(".")[:2])


def test_the_package_graph_has_no_cycle():
    """Between subpackages (``highfidelity.solver``, ``highfidelity.cli``, …) and top-level
    modules the imports point one way."""
    graph: dict[str, set[str]] = {}
    for v, ws in _without_parents(GRAPH).items():
        graph.setdefault(_node(v), set()).update(_node(w) for w in ws if _node(w) != _node(v))
    assert _cycles(graph) == []


def test_no_library_module_imports_the_command_layer_or_argparse():
    bad = []
    for name, path in MODULES.items():
        if _is_cli(name):
            continue
        for dep in GRAPH[name]:
            if _is_cli(dep):
                bad.append(f"{name} -> {dep}")
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import) and any(a.name == "argparse" for a in node.names):
                bad.append(f"{name} imports argparse")
            if isinstance(node, ast.ImportFrom) and node.module == "argparse":
                bad.append(f"{name} imports argparse")
    assert bad == []


def _script_parts(tree: ast.Module) -> list[ast.AST]:
    """A module's own little command line: a ``main`` function (``python -m MODULE``) and
    an ``if __name__ == "__main__":`` block."""
    out = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == "main":
            out.append(node)
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
                and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__"):
            out.append(node)
    return out


def test_only_the_command_layer_prints():
    """Library code returns results; the command layer (and a module's own ``python -m``
    entry point) renders them."""
    bad = []
    for name, path in MODULES.items():
        if _is_cli(name) or name.endswith("__main__"):
            continue
        tree = ast.parse(path.read_text())
        allowed = {id(n) for part in _script_parts(tree) for n in ast.walk(part)}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "print" and id(node) not in allowed):
                bad.append(f"{name}:{node.lineno}")
    assert bad == [], bad


@pytest.mark.parametrize("name", sorted(m for m in MODULES if not m.endswith("__main__")))
def test_every_module_imports(name):
    """Every module imports on its own (a broken import fails here, loudly)."""
    importlib.import_module(name)


#: The limits a reader can hold in view (issue 13); a longer one says why at its top.
MAX_FILE_LINES, MAX_FUNCTION_LINES = 500, 80


def test_long_files_and_functions_say_why():
    """A source file over ~500 lines carries ``# Size: …`` in its first line, a function over
    80 lines ``# Long: …`` as the first line of its body."""
    bad = []
    for name, path in MODULES.items():
        lines = path.read_text().splitlines()
        if len(lines) > MAX_FILE_LINES + 20 and not lines[0].startswith("# Size:"):
            bad.append(f"{path.relative_to(ROOT)}: {len(lines)} lines")
        for node in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                first = node.body[0].lineno - 1
                if n > MAX_FUNCTION_LINES and not lines[first - 1].strip().startswith("# Long:"):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert bad == [], bad
