"""docs/node.md's parameter table is generated from core/parameters.py (``PARAMETERS``, through
``ros.interface.parameter_table``): ``make parameter-table`` rewrites it between its markers,
test_node_docs.py fails on any drift."""

from __future__ import annotations

import sys
from pathlib import Path

from sss_canonical_ros.ros.interface import parameter_table

NODE_MD = Path(__file__).resolve().parents[1] / "docs" / "node.md"
BEGIN = "<!-- parameter table: generated from core/parameters.py by `make parameter-table` -->"
END = "<!-- end of the parameter table -->"


def documented_table(text: str) -> str:
    """The table between the markers of ``text`` (ValueError without them)."""
    head, sep, rest = text.partition(BEGIN + "\n")
    table, sep2, _ = rest.partition("\n" + END)
    if not (sep and sep2):
        raise ValueError(f"docs/node.md lacks the markers {BEGIN!r} ... {END!r}")
    return table


def rewrite(path: Path = NODE_MD) -> bool:
    """Write the generated table between the markers; True when the page changed."""
    text = path.read_text()
    new = text.replace(BEGIN + "\n" + documented_table(text) + "\n" + END,
                       BEGIN + "\n" + parameter_table() + "\n" + END)
    if new != text:
        path.write_text(new)
    return new != text


if __name__ == "__main__":
    print(f"{NODE_MD}: {'rewritten' if rewrite() else 'unchanged'}", file=sys.stderr)
