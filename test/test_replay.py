"""`sss-canonical replay`: synthetic bags replayed equal the core applied to the same pings with
the same altitudes, for every Image encoding, both storages, bare MCAP, SMaRC and
RawSonarImage, and every altitude type."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bagfactory import (
    STORE,
    expected_altitudes,
    header,
    image_msg,
    isclose_nan,
    make_synthetic,
    ok_mask,
    read_canonical,
    survey_messages,
    typed_rows,
    write_bag,
)

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.core import CanonicalConfig, canonicalize
from sss_canonical_ros.io.pings import PING_ENCODINGS
from sss_canonical_ros.io.survey import read_survey
from sss_canonical_ros.replay import replay

CFG = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)


def _image_bag(tmp_path, encoding="mono16", big=False, storage="mcap", pad=0, seed=0, **kw):
    s = make_synthetic(seed=seed)
    rows = typed_rows(s.values, PING_ENCODINGS[encoding])
    msgs = [image_msg(r, t, encoding, big, pad) for r, t in zip(rows, s.ping_stamps, strict=True)]
    path = write_bag(tmp_path / f"in_{storage}", survey_messages(s, msgs, "sensor_msgs/msg/Image",
                                                                  **kw), storage)
    return path, s, rows


def _check_equal_core(out, s, rows, config=CFG, max_age=1.0):
    alts, reasons = expected_altitudes(s, max_age)
    ok = ok_mask(reasons)
    got, stamps, logs, frames = read_canonical(out)
    want = canonicalize(rows[ok], alts[ok], config)
    assert got.shape == want.shape and got.shape[0] == ok.sum() > 0
    assert isclose_nan(got, want)
    np.testing.assert_array_equal(stamps, s.ping_stamps[ok])  # the input's headers
    np.testing.assert_array_equal(logs, s.ping_stamps[ok])  # and log times
    assert set(frames) == {"sss"}
    return reasons


@pytest.mark.parametrize(
    ("encoding", "big"),
    [("mono8", False), ("8UC1", True), ("mono16", False), ("mono16", True), ("16UC1", False),
     ("16UC1", True), ("32FC1", False), ("32FC1", True), ("64FC1", False), ("64FC1", True)],
)
def test_image_encodings_equal_core(tmp_path, encoding, big):
    path, s, rows = _image_bag(tmp_path, encoding, big, pad=4 if big else 0)
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    reasons = _check_equal_core(tmp_path / "out", s, rows)
    # The synthetic survey exercises every association outcome.
    assert {"ok", "no_altitude", "stale_altitude"} <= set(reasons)


def test_summary_counts_by_reason(tmp_path, capsys):
    path, s, rows = _image_bag(tmp_path)
    _, reasons = expected_altitudes(s)
    assert main(["replay", str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    n_ok = reasons.count("ok")
    assert f"read {len(reasons)}, written {n_ok}, skipped {len(reasons) - n_ok}" in out
    assert f"no_altitude {reasons.count('no_altitude')}" in out
    assert f"stale_altitude {reasons.count('stale_altitude')}" in out


def test_sqlite3_storage_equals_core(tmp_path):
    path, s, rows = _image_bag(tmp_path, "16UC1", storage="sqlite3")
    assert (path / "in_sqlite3.db3").is_file()
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    _check_equal_core(tmp_path / "out", s, rows)


def test_bare_mcap_equals_core(tmp_path):
    path, s, rows = _image_bag(tmp_path, "mono8")
    bare = path / f"{path.name}.mcap"
    assert bare.is_file()
    assert main(["replay", str(bare), "-o", str(tmp_path / "out"), "-q"]) == 0
    _check_equal_core(tmp_path / "out", s, rows)


@pytest.mark.parametrize(
    "altitude_type",
    ["std_msgs/msg/Float64", "sensor_msgs/msg/Range", "marine_acoustic_msgs/msg/Dvl"],
)
def test_altitude_types(tmp_path, altitude_type):
    path, s, rows = _image_bag(tmp_path, altitude_type=altitude_type, altitude_topic="/alt")
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    _check_equal_core(tmp_path / "out", s, rows)


def test_smarc_sidescan_equals_core(tmp_path):
    s = make_synthetic(seed=3)
    rows = typed_rows(s.values, np.uint8)
    n = rows.shape[1] // 2
    sound_speed, dr = 1480.0, 0.025
    Sidescan = STORE.types["smarc_msgs/msg/Sidescan"]
    msgs = [
        Sidescan(header=header(t), type=0xE2, time=0, frequency_id=0, gain=0, decimation=1,
                 max_duration=2 * n * dr / sound_speed, sound_speed=sound_speed,
                 port_channel=r[:n][::-1].copy(), starboard_channel=r[n:].copy(),
                 extra_channel=np.zeros(0, np.uint8))
        for r, t in zip(rows, s.ping_stamps, strict=True)
    ]
    path = write_bag(tmp_path / "in", survey_messages(s, msgs, "smarc_msgs/msg/Sidescan",
                                                      ping_topic="/sam/payload/sidescan"))
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    pings = list(read_survey(path))
    assert all(p.slant_resolution == pytest.approx(dr, rel=1e-5) for p in pings)
    cfg = CFG.replace(slant_resolution=pings[0].slant_resolution)
    _check_equal_core(tmp_path / "out", s, rows, cfg)


@pytest.mark.parametrize("big", [False, True])
def test_raw_sonar_image_equals_core(tmp_path, big):
    s = make_synthetic(seed=4)
    rows = typed_rows(s.values, np.uint16)
    n = rows.shape[1] // 2
    sound_speed, dr = 1500.0, 0.02
    types = STORE.types
    msgs = []
    for r, t in zip(rows, s.ping_stamps, strict=True):
        beams = np.stack([r[:n][::-1], r[n:]], axis=1)  # (samples, 2 beams), near to far
        data = beams.astype(">u2" if big else "<u2").tobytes()
        msgs.append(types["marine_acoustic_msgs/msg/RawSonarImage"](
            header=header(t),
            ping_info=types["marine_acoustic_msgs/msg/PingInfo"](
                frequency=600e3, sound_speed=sound_speed,
                tx_beamwidths=np.zeros(0, np.float32), rx_beamwidths=np.zeros(0, np.float32)),
            sample_rate=sound_speed / (2 * dr), samples_per_beam=n, sample0=0,
            tx_delays=np.zeros(2, np.float32), tx_angles=np.zeros(2, np.float32),
            rx_angles=np.array([-math.pi / 2, math.pi / 2], np.float32),
            image=types["marine_acoustic_msgs/msg/SonarImageData"](
                is_bigendian=big, dtype=2, beam_count=2,
                data=np.frombuffer(data, np.uint8).copy()),
        ))
    path = write_bag(tmp_path / "in", survey_messages(
        s, msgs, "marine_acoustic_msgs/msg/RawSonarImage", ping_topic="/sonar/raw"))
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    _check_equal_core(tmp_path / "out", s, rows, CFG.replace(slant_resolution=dr))


def test_params_file_and_overrides(tmp_path):
    path, s, rows = _image_bag(tmp_path)
    params = tmp_path / "p.yaml"
    params.write_text("sss_canonical:\n  ros__parameters:\n    slant_resolution: 0.025\n"
                      "    lambertian_law: cos\n    max_altitude_age: 0.5\n")
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "--params", str(params),
                 "-p", "ground_resolution:=0.04", "-q"]) == 0
    cfg = CanonicalConfig(slant_resolution=0.025, ground_resolution=0.04, lambertian_law="cos")
    _check_equal_core(tmp_path / "out", s, rows, cfg, max_age=0.5)


def test_parameter_slant_resolution_wins_over_message(tmp_path):
    s = make_synthetic(seed=5)
    rows = typed_rows(s.values, np.uint8)
    n = rows.shape[1] // 2
    Sidescan = STORE.types["smarc_msgs/msg/Sidescan"]
    msgs = [Sidescan(header=header(t), type=0, time=0, frequency_id=0, gain=0, decimation=1,
                     max_duration=0.01, sound_speed=1500.0, port_channel=r[:n][::-1].copy(),
                     starboard_channel=r[n:].copy(), extra_channel=np.zeros(0, np.uint8))
            for r, t in zip(rows, s.ping_stamps, strict=True)]
    path = write_bag(tmp_path / "in", survey_messages(s, msgs, "smarc_msgs/msg/Sidescan"))
    assert main(["replay", str(path), "-o", str(tmp_path / "out"), "-q",
                 "-p", "slant_resolution:=0.03"]) == 0
    _check_equal_core(tmp_path / "out", s, rows, CFG)


def test_npz_png_and_waterfall_outputs(tmp_path):
    path, s, rows = _image_bag(tmp_path)
    out, npz, png, raw = (tmp_path / x for x in ("out", "c.npz", "c.png", "r.png"))
    summary = replay(path, out, waterfall=True, npz=npz, png=png, png_raw=raw)
    alts, reasons = expected_altitudes(s)
    ok = ok_mask(reasons)
    with np.load(npz) as z:
        assert z["canonical"].dtype == np.float32
        assert isclose_nan(z["canonical"], canonicalize(rows[ok], alts[ok], CFG))
        np.testing.assert_array_equal(z["stamps_ns"], s.ping_stamps[ok])
        np.testing.assert_allclose(z["altitudes"], alts[ok])
        m = z["canonical"].shape[1] // 2
        assert z["ground_edges"].shape == (m + 1,) and z["ground_centres"].shape == (m,)
        np.testing.assert_allclose(z["display_offsets"][m:], z["ground_centres"])
        assert json.loads(str(z["params"]))["ground_resolution"] == 0.05
    from PIL import Image

    assert Image.open(png).size == (2 * m, ok.sum())
    small = replay(path, tmp_path / "out2", png=tmp_path / "s.png", png_width=50)
    assert Image.open(tmp_path / "s.png").size == (50, ok.sum()) and small.files
    assert Image.open(raw).size == (rows.shape[1], ok.sum())
    # Frames as the node publishes them, at waterfall_rate (2 Hz) in bag time, plus the last.
    logs, frames, next_frame = s.ping_stamps[ok], 0, -math.inf
    for t in logs:
        if t >= next_frame:
            frames, next_frame = frames + 1, t + 500_000_000
    frames += logs[-1] < next_frame - 500_000_000 or logs[-1] != logs[frames and -1]
    assert summary.waterfall_frames in (frames, frames + 1)


def test_waterfall_frames_are_mono8(tmp_path):
    from sss_canonical_ros.io.bags import open_bag

    path, s, rows = _image_bag(tmp_path)
    replay(path, tmp_path / "out", waterfall=True)
    with open_bag(tmp_path / "out") as bag:
        frames = [m.message for m in bag.messages(["/sss/waterfall"])]
    assert frames and all(f.encoding == "mono8" and f.height == 500 for f in frames)
    assert frames[-1].width == read_canonical(tmp_path / "out")[0].shape[1]


def test_xtf_and_imported_bag_replay_alike(tmp_path, xtf_path):
    assert main(["import-xtf", str(xtf_path), "-o", str(tmp_path / "bag"), "-q"]) == 0
    # No parameter file: the bag's metadata carries the sonar's slant resolution.
    assert main(["replay", str(tmp_path / "bag"), "-o", str(tmp_path / "a"), "-q"]) == 0
    assert main(["replay", str(xtf_path), "-o", str(tmp_path / "b"), "-q"]) == 0
    a, sa, _, _ = read_canonical(tmp_path / "a")
    b, sb, _, _ = read_canonical(tmp_path / "b")
    assert a.shape == b.shape == (461, 1200)  # the first ping: no recorded altitude, the sonar's
    assert isclose_nan(a, b)
    np.testing.assert_array_equal(sa, sb)


def test_worker_processes_give_the_same_rows(tmp_path):
    s = make_synthetic(n_pings=700, n=100, seed=7)  # three chunks of 256
    rows = typed_rows(s.values, np.uint16)
    msgs = [image_msg(r, t, "mono16", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    path = write_bag(tmp_path / "in", survey_messages(s, msgs, "sensor_msgs/msg/Image"))
    assert main(["replay", str(path), "-o", str(tmp_path / "a"), "-q"]) == 0
    assert main(["replay", str(path), "-o", str(tmp_path / "b"), "-q", "--jobs", "2"]) == 0
    a, sa, la, _ = read_canonical(tmp_path / "a")
    b, sb, lb, _ = read_canonical(tmp_path / "b")
    assert a.shape[0] > 512 and isclose_nan(a, b)
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_array_equal(la, lb)
    _check_equal_core(tmp_path / "b", s, rows)
