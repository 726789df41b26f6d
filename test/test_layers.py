"""The package's structure stays as docs/development.md draws it: the import contracts of
.importlinter hold (layers, no cycle between siblings), no module is part of an import cycle
(every import counted: inside functions and under TYPE_CHECKING too), imports of the package's
own modules sit at module level (a function-level import is for an optional third-party
dependency only), the documented layer order is the checked one, and no function is longer
than 70 lines.

``commands/main.py`` loads each subcommand's module with ``importlib`` only when that command
runs, deliberately (``sss-canonical --help`` stays instant); that is no import statement and
no edge here."""

from __future__ import annotations

import ast
import configparser
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sss_canonical_ros"
NAME = "sss_canonical_ros"

MAX_FUNCTION_LINES = 70


# -- the package's modules and their imports -------------------------------------------------


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, where: str = "module") -> Iterator[tuple[ast.stmt, str]]:
    """Every import statement with where it sits: module, function or type_checking."""
    for child in ast.iter_child_nodes(tree):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child, where
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            yield from _imports(child, "function")
        elif where == "module" and _is_type_checking(child):
            yield from _imports(child, "type_checking")
        else:
            yield from _imports(child, where)


def _targets(importer: str, node: ast.stmt, modules: Mapping[str, object]) -> list[str]:
    """The modules an import statement names (``from a import b``: ``a.b`` if a module)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    assert isinstance(node, ast.ImportFrom)
    base = node.module or ""
    if node.level:
        parts = importer.split(".")
        is_package = importer + ".__init__" in modules or any(
            m.startswith(importer + ".") for m in modules)
        keep = len(parts) - node.level + (1 if is_package else 0)
        base = ".".join(parts[:keep] + ([node.module] if node.module else []))
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]


def internal_imports(modules: Mapping[str, Path] = MODULES
                     ) -> list[tuple[str, str, str, int]]:
    """``(importer, imported, where, line)`` of every import of the package by itself."""
    out = []
    for name, path in modules.items():
        for node, where in _imports(ast.parse(path.read_text(), str(path))):
            for target in _targets(name, node, modules):
                if target in modules and target != name:
                    out.append((name, target, where, node.lineno))
    return out


def cycles(edges: set[tuple[str, str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), sorted."""
    graph: dict[str, list[str]] = {}
    for a, b in sorted(edges):
        graph.setdefault(a, []).append(b)
        graph.setdefault(b, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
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
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))
    for v in graph:
        if v not in index:
            visit(v)
    return sorted(found)


# -- the checks ------------------------------------------------------------------------------


def test_the_cycle_finder_finds_a_cycle_through_a_function_level_import(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import f\n")
    (pkg / "b.py").write_text("def f():\n    from pkg import a\n    return a\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from . import a\n")
    mods = {".".join(p.relative_to(tmp_path).with_suffix("").parts).removesuffix(".__init__"): p
            for p in pkg.rglob("*.py")}
    edges = internal_imports(mods)
    assert ("pkg.b", "pkg.a", "function", 2) in edges
    assert ("pkg.c", "pkg.a", "type_checking", 3) in edges
    assert cycles({(a, b) for a, b, _, _ in edges}) == [["pkg.a", "pkg.b"]]


def test_no_module_is_part_of_an_import_cycle():
    edges = {(a, b) for a, b, _, _ in internal_imports()}
    assert cycles(edges) == []


def test_the_package_imports_its_own_modules_at_module_level():
    inside = sorted(
        f"{a} -> {b} (line {line})" for a, b, where, line in internal_imports()
        if where == "function")
    assert inside == [], ("a function-level import of the package's own module (an optional "
                          "dependency is imported inside the module that needs it):\n"
                          + "\n".join(inside))


def _contract_layers() -> list[str]:
    config = configparser.ConfigParser()
    config.read(ROOT / ".importlinter")
    return [line.strip() for line in config["importlinter:contract:layers"]["layers"]
            .strip().splitlines()]


def test_the_documented_layers_are_the_checked_ones():
    text = (ROOT / "docs" / "development.md").read_text()
    block = re.search(r"## Layers\n.*?```\n(.*?)```", text, re.S)
    assert block, "docs/development.md has a '## Layers' section with the order in a block"
    documented = [line.split("  ")[0].strip() for line in block.group(1).splitlines()
                  if line.strip()]
    assert documented == _contract_layers()
    # Every sub-package and top-level module of the package has its layer.
    named = {m.strip("()") for layer in _contract_layers() for m in re.split(r"[|:]", layer)}
    children = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()
                if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").exists()}
    assert children <= {n.strip() for n in named}


def test_the_import_contracts_hold():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.skip("import-linter is not installed (requirements-dev.txt)")
    run = subprocess.run([lint, "--no-cache", "--no-logo"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "Contracts: 2 kept, 0 broken." in run.stdout


def test_no_function_is_longer_than_70_lines():
    long = []
    for path in MODULES.values():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                where = f"{path.relative_to(PACKAGE).as_posix()}:{node.name}"
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{where} ({lines} lines)")
    assert long == []
