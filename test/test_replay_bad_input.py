"""`sss-canonical replay` on bad input: one-line errors, non-zero exits, valid partial output,
INPUT never modified, existing outputs never overwritten unasked."""

from __future__ import annotations

import hashlib
import os
import shutil

import numpy as np
import pytest
from bagfactory import (
    STORE,
    image_msg,
    make_synthetic,
    read_canonical,
    survey_messages,
    typed_rows,
    write_bag,
)

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.io.bags import open_bag


def _digest(path):
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


@pytest.fixture()
def bag(tmp_path):
    # 1000 pings of 2 x 1000 noisy mono16 samples: about 4 MB, so four MCAP chunks of 1 MB
    s = make_synthetic(n_pings=1000, n=1000)
    rows = typed_rows(s.values, np.uint16)
    msgs = [image_msg(r, t, "mono16", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    return write_bag(tmp_path / "in", survey_messages(s, msgs, "sensor_msgs/msg/Image"))


def _error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sss-canonical replay: error: "), err
    return err[0]


@pytest.mark.parametrize("fraction", [0.0005, 0.1, 0.3, 0.6, 0.9, 0.9995])
def test_truncated_mcap(tmp_path, bag, capsys, fraction):
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    mcap = cut / "in.mcap"
    os.truncate(mcap, int(mcap.stat().st_size * fraction))
    before = _digest(cut)
    code = main(["replay", str(cut), "-o", str(tmp_path / "out")])
    assert code == 1
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "truncated" in err[0]
    assert _digest(cut) == before  # INPUT untouched
    if fraction < 0.25:  # cut inside the first chunk: nothing can be read
        assert "before its first message" in err[0]
    else:
        # Everything before the cut went through, and the output is a valid bag.
        assert "stopped after" in captured.out
        rows, stamps, _, _ = read_canonical(tmp_path / "out")
        assert 200 < rows.shape[0] < 1000 * fraction or fraction > 0.99
        assert np.all(np.diff(stamps) > 0)
        written = int(captured.out.split("written ")[1].split(",")[0])
        assert written == rows.shape[0]


@pytest.mark.parametrize("fraction", [0.2, 0.7])
def test_truncated_sqlite3(tmp_path, capsys, fraction):
    s = make_synthetic(n_pings=100)
    rows = typed_rows(s.values, np.uint8)
    msgs = [image_msg(r, t, "mono8", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    bag = write_bag(tmp_path / "in", survey_messages(s, msgs, "sensor_msgs/msg/Image"), "sqlite3")
    db = bag / "in.db3"
    os.truncate(db, int(db.stat().st_size * fraction))
    before = _digest(bag)
    assert main(["replay", str(bag), "-o", str(tmp_path / "out")]) == 1
    assert "in.db3" in _error_line(capsys)
    assert _digest(bag) == before


def test_truncated_xtf(tmp_path, xtf_path, capsys):
    cut = tmp_path / "cut.xtf"
    data = xtf_path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["replay", str(cut), "-o", str(tmp_path / "out")]) == 1
    captured = capsys.readouterr()
    assert "truncated or corrupt after" in captured.err
    rows, _, _, _ = read_canonical(tmp_path / "out")
    written = int(captured.out.split("written ")[1].split(",")[0])
    assert 100 < written == rows.shape[0] < 461


def test_topics_refused_for_xtf(tmp_path, xtf_path, capsys):
    assert main(["replay", str(xtf_path), "-o", str(tmp_path / "out"), "--ping-topic", "/x"]) == 1
    assert "XTF file has no topics" in _error_line(capsys)


def test_corrupt_message_is_skipped_and_counted(tmp_path, capsys):
    s = make_synthetic()
    rows = typed_rows(s.values, np.uint16)
    msgs = [image_msg(r, t, "mono16", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    msgs[10].step = 7  # step shorter than the row
    msgs[11].encoding = "rgb8"
    msgs[12].width = 3  # odd
    path = write_bag(tmp_path / "in", survey_messages(s, msgs, "sensor_msgs/msg/Image"))
    assert main(["replay", str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "bad_message 3" in out
    got, stamps, _, _ = read_canonical(tmp_path / "out")
    assert not set(s.ping_stamps[10:13]) & set(stamps)


def test_existing_output_refused_then_overwritten(tmp_path, bag, capsys):
    out = tmp_path / "out"
    assert main(["replay", str(bag), "-o", str(out), "-q"]) == 0
    before = _digest(out)
    assert main(["replay", str(bag), "-o", str(out)]) == 1
    assert "exists" in _error_line(capsys) and _digest(out) == before
    assert main(["replay", str(bag), "-o", str(out), "-q", "--overwrite"]) == 0
    assert read_canonical(out)[0].shape[0] > 0


def test_overwrite_never_deletes_a_folder_that_is_not_a_bag(tmp_path, bag, capsys):
    folder = tmp_path / "notes"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine")
    assert main(["replay", str(bag), "-o", str(folder), "--overwrite"]) == 1
    assert "which is not a bag file; refusing to delete it" in _error_line(capsys)
    assert (folder / "keep.txt").read_text() == "mine"


def test_output_onto_input_refused(tmp_path, bag, capsys):
    before = _digest(bag)
    assert main(["replay", str(bag), "-o", str(bag), "--overwrite"]) == 1
    assert "input" in _error_line(capsys)
    assert main(["replay", str(bag), "-o", str(bag / "sub"), "--overwrite"]) == 1
    _error_line(capsys)
    assert _digest(bag) == before


def test_existing_png_and_npz_refused_before_anything_is_written(tmp_path, bag, capsys):
    png = tmp_path / "c.png"
    png.write_bytes(b"not yours")
    assert main(["replay", str(bag), "-o", str(tmp_path / "out"), "--png", str(png)]) == 1
    assert "c.png exists" in _error_line(capsys)
    assert png.read_bytes() == b"not yours" and not (tmp_path / "out").exists()


def test_unknown_ping_topic_lists_the_bag(tmp_path, bag, capsys):
    assert main(["replay", str(bag), "-o", str(tmp_path / "out"), "--ping-topic", "/nope"]) == 1
    line = _error_line(capsys)
    assert "/nope" in line and "/sss/raw (sensor_msgs/msg/Image, 1000)" in line
    assert "/altitude (std_msgs/msg/Float32" in line
    assert not (tmp_path / "out").exists()


def test_wrong_type_and_ambiguous_topics(tmp_path, capsys):
    s = make_synthetic()
    rows = typed_rows(s.values, np.uint8)
    msgs = [image_msg(r, t, "mono8", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    messages = survey_messages(s, msgs, "sensor_msgs/msg/Image", ping_topic="/port/a")
    messages += [("/port/b", ty, t, m) for topic, ty, t, m in messages[:6] if topic == "/port/a"]
    path = write_bag(tmp_path / "in", sorted(messages, key=lambda x: x[2]))
    assert main(["replay", str(path), "-o", str(tmp_path / "o1")]) == 1
    line = _error_line(capsys)
    assert "several ping topics" in line and "--ping-topic" in line and "/port/b" in line
    assert main(["replay", str(path), "-o", str(tmp_path / "o2"), "--ping-topic", "/altitude"]) == 1
    assert "std_msgs/msg/Float32, not one of" in _error_line(capsys)
    assert main(["replay", str(path), "-o", str(tmp_path / "o3"), "--ping-topic", "/port/a",
                 "-q"]) == 0


def test_no_altitude_topic(tmp_path, capsys):
    s = make_synthetic()
    rows = typed_rows(s.values, np.uint8)
    msgs = [("/sss/raw", "sensor_msgs/msg/Image", int(t), image_msg(r, t, "mono8", False))
            for r, t in zip(rows, s.ping_stamps, strict=True)]
    path = write_bag(tmp_path / "in", msgs)
    # The recorded altitude asked for explicitly: refused with its reason.
    assert main(["replay", str(path), "-o", str(tmp_path / "out"),
                 "-p", "altitude_source:=topic"]) == 1
    assert "no altitude topic" in _error_line(capsys)
    # By default the sonar's own altitude serves, and the summary says so.
    assert main(["replay", str(path), "-o", str(tmp_path / "out2")]) == 0
    out = capsys.readouterr().out
    assert "altitude from the sonar's first seafloor return (the input records none)" in out
    assert "recorded on 0 pings, from the sonar on" in out


@pytest.mark.parametrize(
    ("args", "words"),
    [(["-p", "ground_resolution:=-1"], "ground_resolution must be in"),
     (["-p", "lambertian_law:=cos3"], "lambertian_law must be one of"),
     (["-p", "bogus:=1"], "unknown parameter bogus"),
     (["-p", "lamberian_law:=cos"],
      "unknown parameter lamberian_law (did you mean 'lambertian_law'?)"),
     (["-p", "no_separator"], "NAME:=VALUE"),
     (["--jobs", "0"], "--jobs must be >= 1"),
     (["--png-width", "0"], "--png-width must be >= 1")],
)
def test_refused_parameters(tmp_path, bag, capsys, args, words):
    assert main(["replay", str(bag), "-o", str(tmp_path / "out"), *args]) == 1
    assert words in _error_line(capsys)
    assert not (tmp_path / "out").exists()


def test_a_typo_in_the_params_file_is_refused_with_the_name_it_is_closest_to(
        tmp_path, bag, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("sss_canonical:\n  ros__parameters:\n    lamberian_law: cos\n"
                      "    altitude_sourc: topic\n")
    assert main(["replay", str(bag), "-o", str(tmp_path / "out"), "--params", str(params)]) == 1
    line = _error_line(capsys)
    assert ("unknown parameter altitude_sourc (did you mean 'altitude_source'?), "
            "lamberian_law (did you mean 'lambertian_law'?); known: ") in line
    assert not (tmp_path / "out").exists()


def test_bad_params_file(tmp_path, bag, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("other_node:\n  ros__parameters:\n    x: 1\n")
    assert main(["replay", str(bag), "-o", str(tmp_path / "out"), "--params", str(params)]) == 1
    assert "no section for 'sss_canonical'" in _error_line(capsys)


def test_missing_and_wrong_inputs(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "none"), "-o", str(tmp_path / "out")]) == 1
    assert "does not exist" in _error_line(capsys)
    text = tmp_path / "survey.txt"
    text.write_text("hello")
    assert main(["replay", str(text), "-o", str(tmp_path / "out")]) == 1
    assert "its content matches no known format (formats read:" in _error_line(capsys)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 100)
    assert main(["replay", str(junk), "-o", str(tmp_path / "out")]) == 1
    assert "cannot open bag" in _error_line(capsys)
    fake = tmp_path / "fake.xtf"
    fake.write_bytes(os.urandom(3000))
    assert main(["replay", str(fake), "-o", str(tmp_path / "out")]) == 1
    _error_line(capsys)


def test_usage_errors_exit_2(tmp_path, bag, capsys):
    with pytest.raises(SystemExit) as e:
        main(["replay", str(bag)])  # no -o
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["replay", "--help"])
    assert e.value.code == 0


def test_message_that_does_not_deserialise_is_bad_message(tmp_path, capsys):
    s = make_synthetic(n_pings=20)
    rows = typed_rows(s.values, np.uint8)
    from sss_canonical_ros.io.bags import BagWriter

    with BagWriter(tmp_path / "in") as w:
        for i, (r, t) in enumerate(zip(rows, s.ping_stamps, strict=True)):
            msg = image_msg(r, t, "mono8", False)
            if i == 5:  # a CDR payload cut short
                conn = w._connection("/sss/raw", "sensor_msgs/msg/Image")
                cdr = bytes(STORE.serialize_cdr(msg, "sensor_msgs/msg/Image"))
                w._writer.write(conn, int(t), cdr[:30])
                continue
            w.write("/sss/raw", "sensor_msgs/msg/Image", msg, int(t))
            w.write_float32("/altitude", int(t), 3.0)
    assert main(["replay", str(tmp_path / "in"), "-o", str(tmp_path / "out")]) == 0
    assert "bad_message 1" in capsys.readouterr().out
    with open_bag(tmp_path / "out") as b:
        assert b.topics["/sss/canonical"].count == 19
