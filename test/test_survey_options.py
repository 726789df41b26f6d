"""Every subcommand with a survey option passes it to the reader: ``--xtf-pair``, ``--params``,
``-p``, ``--ping-topic`` and ``--altitude-topic`` each change what the reader does, seen from
outside (the command's exit code and its one line), never through a mock.

Each option is given a value the input cannot satisfy, so the reader itself refuses it and says
which: the one-pair XTF has no pair 5; the bag (the XTF imported) has no topic ``/no/...``; a
``pose_topic`` parameter (from ``-p`` or from the ``--params`` file) that the bag lacks is
refused by the reader that opens the bag. A command that dropped an option on the way would run
to the end and exit 0.
"""

from __future__ import annotations

import argparse
import importlib

import pytest
import yaml

from sss_canonical_ros.commands.main import COMMANDS, main
from sss_canonical_ros.commands.options import survey_source_from
from sss_canonical_ros.io.survey import SurveySource

#: Commands that start a Dask cluster: slower, and across processes.
SLOW = {"batch"}


def _options(name: str) -> set[str]:
    """The option strings of subcommand ``name``'s parser."""
    parser = argparse.ArgumentParser()
    importlib.import_module(COMMANDS[name][0]).add_arguments(parser)
    return {s for a in parser._actions for s in a.option_strings}


#: The subcommands with survey options, read from their parsers.
WITH_PAIR = sorted(n for n in COMMANDS if "--xtf-pair" in _options(n))
WITH_TOPICS = sorted(n for n in COMMANDS if {"--params", "-p", "--ping-topic",
                                             "--altitude-topic"} <= _options(n))


def _command_line(name, survey, csv, out):
    """A valid command line of ``name`` reading ``survey`` and writing under ``out``."""
    s = str(survey)
    return {
        "replay": ["replay", s, "-o", str(out / "bag")],
        "import-xtf": ["import-xtf", s, "-o", str(out / "bag")],
        "evenness": ["evenness", s],
        "sonar-altitude": ["sonar-altitude", s],
        "map-keypoints": ["map-keypoints", s, "--input", str(csv), "--output",
                          str(out / "mapped.csv"), "--to", "canonical"],
        "figures": ["figures", s, "-o", str(out / "fig"), "--max-pings", "100"],
        "mosaic": ["mosaic", s, "-o", str(out / "m.tif"), "--resolution", "0.5"],
        "pairs": ["pairs", s, s, "-o", str(out / "pairs"), "--size", "8"],
        "batch": ["batch", s, "-o", str(out / "batch"), "--workers", "1"],
    }[name]


def _marks(names):
    return [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in names]


@pytest.fixture(scope="module")
def annotations(tmp_path_factory):
    path = tmp_path_factory.mktemp("csv") / "points.csv"
    path.write_text("ping,column\n10,100.5\n")
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory, xtf_path):
    """The real XTF as a bag: /sss/raw, /altitude (Range), /pose and its sonar metadata."""
    out = tmp_path_factory.mktemp("bag") / "scotsman"
    assert main(["import-xtf", str(xtf_path), "-o", str(out), "-q"]) == 0
    return out


def _refused(capsys, code, *words):
    err = capsys.readouterr().err
    assert code == 1, err
    for w in words:
        assert w in err, err
    return err


def test_every_survey_command_is_covered():
    """The lists above are the parsers' own: a new command with survey options joins them."""
    assert set(WITH_TOPICS) == {"replay", "evenness", "sonar-altitude", "map-keypoints",
                                "figures", "mosaic", "pairs", "batch"}
    assert set(WITH_PAIR) == {*WITH_TOPICS, "import-xtf"}


@pytest.mark.parametrize("name", _marks(WITH_PAIR))
def test_xtf_pair_reaches_the_reader(name, xtf_path, annotations, tmp_path, capsys):
    argv = _command_line(name, xtf_path, annotations, tmp_path)
    # The file has one sidescan pair: the reader refuses the sixth, naming it.
    _refused(capsys, main([*argv, "--xtf-pair", "5", "-q"]), "got 5", "pair")


@pytest.mark.parametrize("name", _marks(WITH_TOPICS))
def test_topics_and_parameters_reach_the_reader(name, bag, annotations, tmp_path, capsys):
    argv = _command_line(name, bag, annotations, tmp_path)
    _refused(capsys, main([*argv, "--ping-topic", "/no/pings", "-q"]),
             "ping topic /no/pings is not in the bag")
    _refused(capsys, main([*argv, "--altitude-topic", "/no/altitude", "-q"]),
             "altitude topic /no/altitude is not in the bag")
    _refused(capsys, main([*argv, "-p", "pose_topic:=/no/pose", "-q"]),
             "pose topic /no/pose is not in the bag")
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"sss_canonical": {"ros__parameters": {
        "pose_topic": "/no/pose_from_file"}}}))
    _refused(capsys, main([*argv, "--params", str(params), "-q"]),
             "pose topic /no/pose_from_file is not in the bag")
    # -p wins over the file, as in the node.
    _refused(capsys, main([*argv, "--params", str(params), "-p", "pose_topic:=/no/p", "-q"]),
             "pose topic /no/p is not in the bag")


def test_one_source_from_the_command_line(tmp_path):
    """survey_source_from: the inputs, the file then the overrides, the topics, the pair."""
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    ground_resolution: 0.2\n"
                      "    max_altitude_age: 0.5\n")
    args = argparse.Namespace(inputs=[tmp_path / "a.xtf", tmp_path / "b"], params=params,
                              param=["ground_resolution:=0.1"], ping_topic="/sonar",
                              altitude_topic=None, xtf_pair=1)
    source = survey_source_from(args)
    assert source.paths == (tmp_path / "a.xtf", tmp_path / "b")
    assert source.params == {"ground_resolution": 0.1, "max_altitude_age": 0.5}
    assert (source.ping_topic, source.altitude_topic, source.xtf_pair) == ("/sonar", None, 1)
    each = source.each()
    assert [s.path for s in each] == list(source.paths)
    assert all(s.params == source.params and s.xtf_pair == 1 for s in each)
    with pytest.raises(ValueError, match="one input"):
        _ = source.path
    assert SurveySource.of(tmp_path / "a.xtf") == SurveySource(tmp_path / "a.xtf")
