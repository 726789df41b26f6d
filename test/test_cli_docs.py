"""The command lists of README.md, docs/cli.md and docs/spec.md against the parser of
``sss-canonical``: a subcommand added, renamed or removed fails here until the front door, the
reference and the contract say so."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from sss_canonical_ros.commands import main as entry

ROOT = Path(__file__).resolve().parent.parent


def _parser_commands() -> set[str]:
    """The COMMAND choices of the entry point's parser (what ``sss-canonical --help`` lists)."""
    parser = entry._top_parser()
    (command,) = [a for a in parser._actions if a.dest == "command"]
    assert isinstance(command, argparse.Action) and command.choices
    return set(command.choices)


def _readme_commands() -> set[str]:
    """The subcommands of the sentence "the command line `sss-canonical` (`a`, `b`, ...)"."""
    text = (ROOT / "README.md").read_text()
    found = re.search(r"`sss-canonical` \(([^)]*)\)", text)
    assert found, "README.md names the command line's subcommands in one parenthesis"
    return set(re.findall(r"`([a-z][a-z-]*)`", found.group(1)))


def _cli_table_commands() -> set[str]:
    """The first word of each row of docs/cli.md's command table (| `replay INPUT ...` |)."""
    text = (ROOT / "docs" / "cli.md").read_text()
    table = text.split("| command | does |", 1)[1].split("\n\n", 1)[0]
    return set(re.findall(r"^\| `([a-z][a-z-]*)[ `]", table, flags=re.MULTILINE))


def _spec_commands() -> set[str]:
    """docs/spec.md section 4: ``replay`` and the "Other subcommands (...)" it lists."""
    text = (ROOT / "docs" / "spec.md").read_text()
    section = text.split("## 4. Command line", 1)[1].split("\n## ", 1)[0]
    others = re.search(r"Other subcommands \(([^)]*)\)", section)
    assert others, "docs/spec.md section 4 lists the other subcommands"
    return {"replay", *re.findall(r"`([a-z][a-z-]*)`", others.group(1))}


@pytest.mark.parametrize("where", [_readme_commands, _cli_table_commands, _spec_commands],
                         ids=["README.md", "docs/cli.md", "docs/spec.md"])
def test_the_docs_name_every_subcommand_of_the_parser(where):
    parser = _parser_commands()
    assert parser == set(entry.COMMANDS)
    named = where()
    assert named == parser, (f"missing: {sorted(parser - named)}, "
                             f"not a subcommand: {sorted(named - parser)}")


def test_the_lists_are_read_from_the_docs_not_assumed():
    """The readers find what is there: a list that lost one command would be caught."""
    assert {"replay", "pairs", "batch", "mosaic"} <= _cli_table_commands()
    assert len(_readme_commands()) >= 10 and len(_spec_commands()) >= 10
