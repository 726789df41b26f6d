"""docs/node.md's parameter table is the code's (core/parameters.py ``PARAMETERS``): generated
by ``make parameter-table``, and read back here row by row, so a default, a range, a meaning or
a parameter that drifts from the code fails."""

from __future__ import annotations

import pytest
from node_docs import NODE_MD, documented_table

from sss_canonical_ros.core.parameters import DEFAULTS, PARAMETERS
from sss_canonical_ros.ros.interface import parameter_table


def _rows() -> dict[str, list[str]]:
    lines = documented_table(NODE_MD.read_text()).splitlines()
    assert lines[0] == "| name | type | default | range / choices | meaning |"
    cells = [[c.strip() for c in line.split("|")[1:-1]] for line in lines[2:]]
    return {c[0].strip("`"): c for c in cells}


def test_the_page_holds_the_generated_table():
    assert documented_table(NODE_MD.read_text()) == parameter_table(), (
        "docs/node.md's parameter table differs from core/parameters.py: make parameter-table")


def test_every_parameter_and_default_of_the_code_is_on_the_page():
    rows = _rows()
    assert list(rows) == [p.name for p in PARAMETERS]  # every one, in the code's order
    for spec in PARAMETERS:
        name, type_, default, allowed, meaning = rows[spec.name]
        want = DEFAULTS[spec.name]
        shown = default.strip("`")
        if isinstance(want, bool):
            assert shown == str(want).lower(), spec.name
        elif isinstance(want, (int, float)):
            assert type(want)(shown) == want and type_ == type(want).__name__, spec.name
        else:
            assert shown == (want or '""'), spec.name
        if spec.choices:
            assert allowed.split(", ") == list(spec.choices), spec.name
        assert meaning == spec.description, spec.name
    # The values the page once gave wrong.
    assert rows["lambertian_law"][2] == "`adaptive`"
    assert rows["altitude_source"][2] == "`topic_then_sonar`"
    assert "sonar_calibration" in rows


def test_a_drifted_page_is_told(tmp_path):
    import node_docs

    page = tmp_path / "node.md"
    page.write_text(NODE_MD.read_text().replace("| `adaptive` |", "| `cos2` |"))
    assert documented_table(page.read_text()) != parameter_table()
    assert node_docs.rewrite(page) and documented_table(page.read_text()) == parameter_table()
    assert not node_docs.rewrite(page)  # the second time: nothing to change
    page.write_text("no markers")
    with pytest.raises(ValueError, match="lacks the markers"):
        documented_table(page.read_text())
