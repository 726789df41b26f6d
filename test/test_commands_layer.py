"""``commands/`` is the command line only: no module of the library imports it (a function-level
import included); only ``demo/`` may, to run the command line as a user would."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "sss_canonical_ros"


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at any depth (inside functions too), made absolute."""
    found: set[str] = set()
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's own package upwards
                base = ".".join(parts[: len(parts) - node.level])
                found.add(f"{base}.{node.module}" if node.module else base)
            else:
                found.add(node.module or "")
    return found


def test_nothing_below_commands_imports_commands():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        where = path.relative_to(PACKAGE).parts[0]
        if where in ("commands", "demo"):
            continue
        bad = sorted(m for m in _imports(path)
                     if m == "sss_canonical_ros.commands"
                     or m.startswith("sss_canonical_ros.commands."))
        if bad:
            offenders.append(f"{path.relative_to(PACKAGE)}: {', '.join(bad)}")
    assert not offenders, offenders


def test_the_walk_sees_function_level_imports():
    """The reader finds an import inside a function (as batch/mosaic.py had one)."""
    imports = _imports(PACKAGE / "demo" / "make.py")
    assert "sss_canonical_ros.commands.main" in imports
