"""Inputs are told by their content (io.formats): an XTF or MCAP without its extension is read,
the formats of other sidescans are named, a folder that is not a bag says why."""

from __future__ import annotations

import shutil
import struct

import numpy as np
import pytest
from bagfactory import image_msg, make_synthetic, survey_messages, write_bag

from sss_canonical_ros.batch.inputs import find_inputs
from sss_canonical_ros.commands.main import main
from sss_canonical_ros.io.formats import InputFormat, UnreadableInputError, input_format, sniff
from sss_canonical_ros.io.xtf_writer import write_survey_xtf

READ = "(formats read: a rosbag2 folder (sqlite3 or MCAP storage), an MCAP file or an XTF file"

#: The first bytes of each format not read, as their recorders write them (io.formats cites
#: the references): the name the error must give.
FOREIGN = {
    "lowrance.sl2": (struct.pack("<HHHH", 2, 0, 1970, 0) + bytes(200), "a Lowrance SL2 log"),
    "lowrance.sl3": (struct.pack("<HHHH", 3, 1, 3200, 0) + bytes(200), "a Lowrance SL3 log"),
    "B001.DAT": (bytes([0xC1, 0, 0, 1]) + bytes(60), "a Humminbird DAT file"),
    "B002.SON": (b"\xc0\xde\xab\x21\x80" + bytes(200), "a Humminbird SON file"),
    "B002.IDX": (struct.pack(">II", 0, 0) + struct.pack(">II", 100, 1234), "a Humminbird IDX"),
    "line.jsf": (struct.pack("<HBBHBBBBhI", 0x1601, 12, 0, 80, 2, 20, 0, 0, 0, 500)
                 + bytes(500), "an EdgeTech JSF file"),
    "line.sdf": (b"\xff\xff\xff\xff" + struct.pack("<II", 4000, 5001) + bytes(512),
                 "a Klein SDF file"),
    "line.rsd": (bytes([6, 0x04]) + struct.pack("<I", 0xD9264B7C) + bytes(300),
                 "a Garmin RSD file"),
}


def _xtf(path, n=12):
    path.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(3)
    rows = rng.integers(50, 4000, size=(n, 2 * 256)).astype(np.uint16)
    write_survey_xtf(path, rows, slant_range=20.0, altitudes=[4.0] * n)
    return path


def _bag(path):
    s = make_synthetic()
    rows = (s.values * 60000).astype(np.uint16)
    msgs = [image_msg(r, t, "mono16", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    return write_bag(path, survey_messages(s, msgs, "sensor_msgs/msg/Image"))


@pytest.mark.parametrize("name", sorted(FOREIGN))
def test_formats_not_read_are_named(tmp_path, name, capsys):
    data, named = FOREIGN[name]
    path = tmp_path / name
    path.write_bytes(data)
    found = sniff(path)
    assert found is not None and not found.read and found.named.startswith(named)
    with pytest.raises(UnreadableInputError, match="not read by this version"):
        input_format(path)
    # The name does not decide: the same bytes under another name are the same format.
    renamed = tmp_path / "recording.bin"
    shutil.copy(path, renamed)
    if found is not InputFormat.HUMMINBIRD_IDX:  # an IDX has no magic: its name and layout
        assert sniff(renamed) is found
    assert main(["replay", str(path), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path} is {named}" in err[0] and READ in err[0], err
    assert not (tmp_path / "out").exists()


def test_an_xtf_without_extension_replays(tmp_path, capsys):
    source = _xtf(tmp_path / "survey.xtf")
    bare = tmp_path / "SURVEY_0001"
    shutil.copy(source, bare)
    upper = tmp_path / "SURVEY.XTF"
    shutil.copy(source, upper)
    assert sniff(bare) is InputFormat.XTF and input_format(upper) is InputFormat.XTF
    for name, path in (("bare", bare), ("upper", upper)):
        assert main(["replay", str(path), "-o", str(tmp_path / f"out_{name}"),
                     "-p", "altitude_source:=topic"]) == 0, capsys.readouterr().err
        out = capsys.readouterr().out
        assert "XTF sonar pings" in out and "12 canonical pings" in out, out


def test_a_bare_mcap_is_told_by_its_magic(tmp_path, capsys):
    bag = _bag(tmp_path / "bag")
    storage = next(bag.glob("*.mcap"))
    for name in ("RECORDING.MCAP", "recording"):
        shutil.copy(storage, tmp_path / name)
        assert sniff(tmp_path / name) is InputFormat.MCAP
        assert main(["replay", str(tmp_path / name), "-o", str(tmp_path / f"out_{name}"),
                     "-p", "altitude_source:=topic"]) == 0, capsys.readouterr().err
        out = capsys.readouterr().out
        assert "read" in out and "40" in out
    # Nothing was left beside the inputs (the link rosbags needs lives in a temporary folder).
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == [
        "RECORDING.MCAP", "recording"]


def test_sqlite_and_bag_folders_are_told_by_their_content(tmp_path):
    bag = _bag(tmp_path / "sqlite_bag")
    assert sniff(bag) is InputFormat.ROSBAG2
    # write_bag with sqlite3 storage
    s = make_synthetic()
    rows = (s.values * 60000).astype(np.uint16)
    msgs = [image_msg(r, t, "mono16", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    db = write_bag(tmp_path / "db_bag", survey_messages(s, msgs, "sensor_msgs/msg/Image"),
                   storage="sqlite3")
    storage = next(db.glob("*.db3"))
    assert sniff(storage) is InputFormat.SQLITE3 and InputFormat.SQLITE3.is_bag


def test_a_folder_that_is_not_a_bag_says_why_and_points_to_batch(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["replay", str(empty), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "without metadata.yaml" in err and READ in err and "batch" not in err
    archive = tmp_path / "archive"
    _bag(archive / "day1" / "line_a")
    _xtf(archive / "day2" / "line_b")  # no extension: found by its content
    assert main(["replay", str(archive), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "without metadata.yaml" in err[0] and "holds 2 surveys" in err[0]
    assert f"sss-canonical batch {archive} -o OUTDIR" in err[0]


def test_batch_finds_inputs_by_content(tmp_path):
    archive = tmp_path / "archive"
    _bag(archive / "bag_a")
    _xtf(archive / "LINE_B")
    _xtf(archive / "line_c.XTF")
    (archive / "notes.txt").write_text("not a survey")
    (archive / "lowrance.sl2").write_bytes(FOREIGN["lowrance.sl2"][0])
    (archive / "damaged.xtf").write_bytes(b"not an XTF file at all")  # found: it will fail
    found = find_inputs([archive], tmp_path / "out")
    assert [(i.path.name, i.missing) for i in found] == [
        ("LINE_B", ""), ("bag_a", ""), ("damaged.xtf", ""), ("line_c.XTF", "")]
    given = find_inputs([archive / "lowrance.sl2", archive / "notes.txt"], tmp_path / "out")
    assert "is a Lowrance SL2 log: not read by this version" in given[0].missing
    assert "its content matches no known format" in given[1].missing


def test_import_xtf_names_what_it_was_given(tmp_path, capsys):
    path = tmp_path / "survey.xtf"
    path.write_bytes(FOREIGN["line.jsf"][0])
    assert main(["import-xtf", str(path), "-o", str(tmp_path / "bag")]) == 1
    assert "is an EdgeTech JSF file, not an XTF file" in capsys.readouterr().err


def test_a_damaged_file_keeps_its_readers_error(tmp_path, capsys):
    # Content that matches nothing: the extension decides, and the reader says what is wrong.
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 100)
    assert input_format(junk) is InputFormat.MCAP
    assert main(["replay", str(junk), "-o", str(tmp_path / "out")]) == 1
    assert "cannot open bag" in capsys.readouterr().err
