"""The conventions every ``sss-canonical`` subcommand keeps: exit codes, ``-q/--quiet``,
``--progress`` (a tqdm bar on stderr), and summaries printed as aligned tables."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sss_canonical_ros.commands.main import COMMANDS, main

TINY = ["--lines", "3", "--pings", "240", "--samples", "512", "--range", "30",
        "--line-spacing", "15", "--altitudes", "4,6,8", "--blocks", "10", "--seed", "2"]


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "survey"
    assert main(["simulate", "-o", str(out), "-q", *TINY]) == 0
    return out


@pytest.fixture(scope="module")
def annotations(tmp_path_factory):
    path = tmp_path_factory.mktemp("csv") / "points.csv"
    path.write_text("ping,column,label\n10,100.5,a\n200,900,b\n")
    return path


def _command_line(name, xtf, sim, csv, out):
    """A small, valid command line of subcommand ``name`` writing under ``out``."""
    return {
        "replay": ["replay", str(xtf), "-o", str(out / "bag")],
        "import-xtf": ["import-xtf", str(xtf), "-o", str(out / "bag")],
        "evenness": ["evenness", str(xtf)],
        "map-keypoints": ["map-keypoints", str(xtf), "--input", str(csv), "--output",
                          str(out / "mapped.csv"), "--to", "canonical"],
        "sonar-altitude": ["sonar-altitude", str(xtf)],
        "simulate": ["simulate", "-o", str(out / "sim"), *TINY, "--no-pairs"],
        "evaluate": ["evaluate", str(sim / "pairs"), "--no-descriptors"],
        "figures": ["figures", str(xtf), "-o", str(out / "fig"), "--max-pings", "100"],
        "batch": ["batch", str(xtf), "-o", str(out / "batch"), "--workers", "1"],
        "mosaic": ["mosaic", str(xtf), "-o", str(out / "m.tif"), "--resolution", "0.5"],
        "pairs": ["pairs", str(xtf), str(xtf), "-o", str(out / "pairs"), "--size", "8"],
        "play": ["play", str(xtf), "--rate", "1000", "--topics", "/sss/raw"],  # into DDS
    }[name]


#: Every subcommand reads a survey or a folder of pairs: each draws a progress bar.
WITH_BAR = tuple(sorted(COMMANDS))


def test_no_command_prints_usage_and_exits_2(capsys):
    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("usage: sss-canonical") and "COMMAND is required" in err


def test_help_exits_0_and_an_unknown_command_exits_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    assert "map-keypoints" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["no-such-command"])
    assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_the_installed_command_without_arguments_exits_2():
    done = subprocess.run([sys.executable, "-m", "sss_canonical_ros.commands.main"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert "usage: sss-canonical" in done.stderr


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_has_quiet_and_progress(name, capsys):
    with pytest.raises(SystemExit) as e:
        main([name, "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "-q, --quiet" in text and "--progress" in text and "Exit codes" in text
    # -q and --progress contradict each other: a usage error.
    with pytest.raises(SystemExit) as e:
        main([name, "-q", "--progress"])
    assert e.value.code == 2


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_quiet_prints_nothing_and_still_writes(name, xtf_path, sim_dir, annotations, tmp_path,
                                               capsys):
    args = _command_line(name, xtf_path, sim_dir, annotations, tmp_path)
    assert main([*args, "-q"]) == 0
    out, err = capsys.readouterr()
    assert out == "", out
    assert "it/s" not in err and "ping/s" not in err and "%|" not in err
    if name in ("replay", "import-xtf", "simulate", "figures", "map-keypoints"):
        assert any(tmp_path.iterdir())  # the files are written all the same


@pytest.mark.parametrize("name", WITH_BAR)
def test_progress_draws_a_tqdm_bar_on_stderr_when_forced(name, xtf_path, sim_dir, annotations,
                                                         tmp_path, capsys):
    args = _command_line(name, xtf_path, sim_dir, annotations, tmp_path)
    assert main([*args, "--progress"]) == 0
    out, err = capsys.readouterr()
    assert f"{name}:" in err and ("ping" in err or "pair" in err or "msg" in err), err
    assert out  # the summary is still printed on stdout, the bar never goes there
    assert "\r" not in out


@pytest.mark.parametrize("name", ["replay", "evaluate"])  # one Bar class decides for all
def test_no_bar_when_stderr_is_not_a_terminal(name, xtf_path, sim_dir, annotations, tmp_path,
                                              capsys):
    args = _command_line(name, xtf_path, sim_dir, annotations, tmp_path)
    assert main(args) == 0
    _, err = capsys.readouterr()
    assert f"{name}:" not in err and "\r" not in err


def _tables(text: str) -> list[tuple[str, list[str]]]:
    """``(header, rows)`` of every table in ``text``: a line above a rule of dash runs."""
    lines = text.splitlines()
    found = []
    for i, rule in enumerate(lines):
        if i and rule.strip() and set(rule.strip()) <= {"-", " "} and "-" in rule:
            rows = []
            for row in lines[i + 1:]:
                if not row.strip():
                    break
                rows.append(row)
            found.append((lines[i - 1], rows, rule))
    return [(h, r) for h, r, rule in found if _aligned(rule, [h, *r])]


def _aligned(rule: str, rows: list[str]) -> bool:
    """Every row fits the rule and has a space wherever the rule has a gap between columns."""
    gaps = [k for k, c in enumerate(rule) if c == " "]
    for row in rows:
        assert len(row) <= len(rule), (row, rule)
        for k in gaps:
            assert k >= len(row) or row[k] == " ", f"column gap {k} crossed in {row!r}"
    return True


@pytest.mark.parametrize(("name", "headers"), [
    ("evenness", [["law", "CV", "30", "35"]]),
    ("sonar-altitude", [["sonar - recorded altitude", "m"]]),
])
def test_summaries_are_aligned_tables(name, headers, xtf_path, sim_dir, annotations, tmp_path,
                                      capsys):
    assert main(_command_line(name, xtf_path, sim_dir, annotations, tmp_path)) == 0
    text = capsys.readouterr().out
    assert "{" not in text and "}" not in text  # no Python dict or format left over
    tables = _tables(text)
    assert len(tables) == len(headers)
    for (header, rows), words in zip(tables, headers, strict=True):
        assert all(w in header for w in words), header
        assert rows
    if name == "evenness":
        laws = [r.split()[0] for r in tables[0][1]]
        assert laws == ["none", "cos", "cos2", "cot", "adaptive"]


@pytest.mark.parametrize(("name", "names", "line"), [
    # The first ping has no recorded altitude: the sonar's serves (altitude_source default).
    ("replay", ["input", "pings", "output", "params", "altitude", "time"],
     "read 461, written 461, skipped 0"),
    ("simulate", ["survey", "output", "truth", "pairs", "time"], "3 lines x 240 pings"),
])
def test_summaries_are_aligned_name_value_lines(name, names, line, xtf_path, sim_dir,
                                                annotations, tmp_path, capsys):
    assert main(_command_line(name, xtf_path, sim_dir, annotations, tmp_path)) == 0
    lines = capsys.readouterr().out.splitlines()
    found = [x.split()[0] for x in lines]
    assert [n for n in found if n in names] == names  # in this order, others between
    starts = {len(x) - len(x[len(n):].lstrip()) for x, n in zip(lines, found, strict=True)}
    assert len(starts) == 1  # every value starts in the same column
    assert any(line in x for x in lines)


def test_table_right_aligns_numbers_and_refuses_ragged_rows():
    from sss_canonical_ros.render.table import table

    text = table(["name", "n"], [["a", "5"], ["bbb", "100"]])
    assert text.splitlines() == ["name    n", "----  ---", "a       5", "bbb   100"]
    with pytest.raises(ValueError):
        table(["a", "b"], [["1"]])


def test_without_tqdm_the_commands_run_without_a_bar(xtf_path, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm -> ImportError
    assert main(["sonar-altitude", str(xtf_path), "--progress"]) == 0
    out, err = capsys.readouterr()
    assert "no progress bar without tqdm" in err and "%|" not in err
    assert "median |error|" in out
    assert main(["sonar-altitude", str(xtf_path)]) == 0
    assert capsys.readouterr().err == ""


def test_without_matplotlib_a_picture_is_one_line_of_error(xtf_path, tmp_path, capsys,
                                                            monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    png = tmp_path / "alt.png"
    assert main(["sonar-altitude", str(xtf_path), "-q", "--png", str(png)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sss-canonical sonar-altitude: error: pictures need matplotlib: "
                   "pip install 'sss_canonical_ros[plots]'"]
    assert not png.exists()
