"""Real sonars on files the package has never seen: altitude, geometry, defaults.

The files have the traits of other sonars, built (sim.traits, io.xtf_writer) from the
repository's real pings and from the simulator, with the true altitude kept:

- a wide-beam sonar that sees nadir (a sharp specular spike at exactly h, like a Reson SeaBat),
  1-byte samples, its tilt and beam width in the header, an extra bathymetry channel;
- a towed sonar recorded without altitude, 512 samples of 1 byte, with a long bright target in
  the water column (on one side; on both, like a fish school under the towfish);
- a simulated wide-beam sonar with a specular nadir, and one without (calibration).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.core.altitude import AltitudeLookup
from sss_canonical_ros.core.enums import FirstReturnKind
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.evaluation.altitude import trace_altitude
from sss_canonical_ros.evaluation.evenness import measure_evenness
from sss_canonical_ros.io.xtf import ChannelKind, read_xtf
from sss_canonical_ros.io.xtf_writer import write_survey_xtf
from sss_canonical_ros.sim import SurveyOptions, simulate_survey, traits

N_PINGS = 240  # of the real file's 460 with an altitude: enough for every trait, and quick
TARGET = slice(60, 180)  # the pings with a water-column target


@pytest.fixture(scope="module")
def real(xtf_path):
    pings = [p for p in read_xtf(xtf_path) if math.isfinite(p.altitude)][:N_PINGS]
    return {
        "rows": np.stack([p.row for p in pings]).astype(np.float64),
        "altitude": np.array([p.altitude for p in pings]),
        "stamps": np.array([p.stamp for p in pings]),
        "pitch": np.array([p.pitch for p in pings]),
        "slant_range": pings[0].slant_range,
        "dr": pings[0].slant_resolution,
    }


@pytest.fixture(scope="module")
def files(real, tmp_path_factory):
    d = tmp_path_factory.mktemp("sonars")
    r, h, dr = real["rows"], real["altitude"], real["dr"]
    common = dict(stamps=real["stamps"], pitch=real["pitch"])
    nadir = traits.quantise(traits.nadir_echo(r, h, dr), "u1")
    write_survey_xtf(d / "nadir.xtf", nadir, real["slant_range"], altitudes=h, tilt_deg=30.0,
                     beam_width_deg=90.0, extra=[ChannelKind.BATHYMETRY], **common)
    towed = traits.downsample(r, 2)
    one_side = traits.quantise(traits.water_column_target(towed, h, 2 * dr, TARGET),
                               "u1")
    school = traits.water_column_target(towed, h, 2 * dr, TARGET)
    school = traits.quantise(traits.water_column_target(school, h, 2 * dr, TARGET,
                                                        side=1, seed=5), "u1")
    write_survey_xtf(d / "towed.xtf", one_side, real["slant_range"], **common)  # no altitude
    write_survey_xtf(d / "school.xtf", school, real["slant_range"], **common)
    return d


def _errors(trace, truth):
    est = np.asarray(trace.estimate)
    return est - truth, est


def _jump_rate(est):
    return float(np.mean(np.abs(np.diff(est)) > 0.5))


def test_a_nadir_seeing_sonar_is_told_from_its_spike_and_meets_the_targets(files, real):
    trace = trace_altitude(files / "nadir.xtf")  # no parameters: the header's 30 / 90 deg
    err, est = _errors(trace, real["altitude"])
    a = np.abs(err[np.isfinite(err)])
    assert a.size >= 0.99 * err.size
    assert np.median(a) <= 0.35 and np.median(a) <= 0.02 * np.median(real["altitude"])
    assert np.percentile(a, 95) <= 0.8
    assert _jump_rate(est) <= 0.01
    # The beam-edge model with the header's geometry would be 3.4 % low on every ping.
    edge = math.sin(math.radians(75.0))
    first = np.nanmean([trace.first_port, trace.first_starboard], axis=0)
    assert np.nanmedian(first * edge - real["altitude"]) < -0.03 * np.median(real["altitude"])


@pytest.mark.parametrize("name", ["towed", "school"])
def test_a_water_column_target_is_not_taken_as_the_floor(files, real, name):
    trace = trace_altitude(files / f"{name}.xtf")
    err, est = _errors(trace, real["altitude"])
    target = TARGET
    assert np.isfinite(est).mean() >= 0.99
    assert np.nanmedian(np.abs(err)) <= 0.15 and np.nanpercentile(np.abs(err), 95) <= 0.5
    assert np.nanmax(np.abs(err[target])) <= 0.8  # never the target (at 0.45 to 0.75 h)
    assert _jump_rate(est) <= 0.01
    assert trace.summary()["compared"] == 0  # the file records no altitude


def test_the_school_is_the_first_return_of_both_sides(files, real):
    """The trait is real: both sides' first return is the school under the towfish (a tracker
    that re-locks on any run of two-sided outliers would take it), flagged not floor-like
    because water follows it before the floor."""
    from sss_canonical_ros.core import CanonicalConfig
    from sss_canonical_ros.core.bottom import side_returns
    from sss_canonical_ros.core.transform import display_to_sides

    pings = list(read_xtf(files / "school.xtf"))
    cfg = CanonicalConfig(slant_resolution=pings[0].slant_resolution, ground_resolution=0.05)
    first = [side_returns(display_to_sides(p.row[np.newaxis])[0], cfg) for p in pings[100:110]]
    for port, starboard in first:  # both sides' first return is the school, not the floor
        assert port[0].slant_range < 0.8 * starboard[-1].slant_range
        assert not port[0].floor_like and not starboard[0].floor_like


def test_no_altitude_in_the_file_still_gives_every_row(files, tmp_path, capsys):
    png_raw, npz = tmp_path / "raw.png", tmp_path / "c.npz"
    assert main(["replay", str(files / "towed.xtf"), "-o", str(tmp_path / "out"),
                 "--png-raw", str(png_raw), "--npz", str(npz)]) == 0
    out = capsys.readouterr().out
    assert f"read {N_PINGS}, written {N_PINGS}, skipped 0" in out
    assert f"recorded on 0 pings, from the sonar on {N_PINGS}" in out
    assert png_raw.stat().st_size > 0
    with np.load(npz) as z:
        assert np.isfinite(z["altitudes"]).all()


def test_the_file_header_geometry_is_the_default_and_is_reported(files, tmp_path, capsys):
    npz = tmp_path / "c.npz"
    assert main(["replay", str(files / "nadir.xtf"), "-o", str(tmp_path / "a"), "--npz",
                 str(npz)]) == 0
    out = capsys.readouterr().out
    assert "depression_deg 30 (file header), beam_width_deg 90 (file header)" in out
    assert "lambertian_law adaptive (default)" in out
    with np.load(npz) as z:
        params = json.loads(str(z["params"]))
    assert params["beam_width_deg"] == 90.0
    assert params["parameter_sources"]["beam_width_deg"] == "file header"
    assert params["parameter_sources"]["slant_resolution"] == "each ping"
    # A parameter the user sets wins, and is reported as such.
    assert main(["replay", str(files / "nadir.xtf"), "-o", str(tmp_path / "b"), "-q", "--npz",
                 str(tmp_path / "b.npz"), "-p", "beam_width_deg:=50.0"]) == 0
    with np.load(tmp_path / "b.npz") as z:
        params = json.loads(str(z["params"]))
    assert params["beam_width_deg"] == 50.0
    assert params["parameter_sources"]["beam_width_deg"] == "parameter"
    assert params["parameter_sources"]["depression_deg"] == "file header"


@pytest.mark.parametrize("name", ["nadir", "towed"])
def test_the_default_law_is_even_on_every_file(files, name):
    report = measure_evenness(files / f"{name}.xtf")
    assert report.default_law == "adaptive"
    assert report.cv["adaptive"] <= 0.10
    assert report.cv["cos2"] > 0.5  # the paper's law darkens these recorders' near range


def test_the_default_law_is_even_on_the_repository_file(xtf_path):
    report = measure_evenness(xtf_path)
    assert report.pings_used == 461  # the first ping, without altitude, takes the sonar's
    assert report.cv[report.default_law] <= 0.10


def _simulated(beam_width, depression, n_pings=240, seed=3):
    o = SurveyOptions(lines=1, pings=n_pings, samples=600, slant_range=30.0, blocks=8,
                      altitudes=(6.0,), beam_width_deg=beam_width, depression_deg=depression,
                      seed=seed)
    line = simulate_survey(o).lines[0]
    return o, line.raw.astype(np.float64), line.altitudes


def test_a_simulated_wide_beam_with_a_specular_nadir(tmp_path):
    o, rows, h = _simulated(90.0, 30.0)
    rows = traits.quantise(traits.nadir_echo(rows, h, o.slant_resolution), "u1")
    path = tmp_path / "sim.xtf"
    write_survey_xtf(path, rows, o.slant_range, tilt_deg=30.0, beam_width_deg=90.0)
    trace = trace_altitude(path)
    err = np.asarray(trace.estimate) - h
    a = np.abs(err[np.isfinite(err)])
    assert a.size >= 0.98 * err.size
    assert np.median(a) <= min(0.35, 0.02 * np.median(h)) and np.percentile(a, 95) <= 0.8


def test_calibration_against_a_recorded_altitude_carries_over_its_gaps():
    """A sonar whose first return fits neither model (the simulator's beam sees the floor
    from nadir, without a spike): where the altitude topic serves, the sonar learns its factor;
    where the topic drops out, the calibrated sonar fills in."""
    o, rows, h = _simulated(60.0, 30.0)
    base = {"slant_resolution": o.slant_resolution, "altitude_source": "topic_then_sonar"}
    results = {}
    for calibrate in (True, False):
        pipe = PingPipeline({**base, "sonar_calibration": calibrate})
        got = []
        for i, (row, a) in enumerate(zip(rows, h, strict=True)):
            topic = (AltitudeLookup(float(a), "ok", 0.0) if i < 120
                     else AltitudeLookup(math.nan, "no_altitude", math.nan))
            d = pipe.decide(row, topic)
            got.append((d.altitude, str(d.source)))
        results[calibrate] = got
        kind = pipe.sonar_estimator(o.slant_resolution).kind
        assert kind is (FirstReturnKind.CALIBRATED if calibrate else FirstReturnKind.BEAM_EDGE)
    for calibrate, want in ((True, 0.02), (False, None)):
        alts = np.array([a for a, _ in results[calibrate][120:]])
        assert {s for _, s in results[calibrate][120:]} == {"sonar"}
        rel = np.median(np.abs(alts - h[120:]) / h[120:])
        if want is not None:
            assert rel <= want
        else:
            assert rel > 0.05  # uncalibrated, the beam-edge model is far off on this sonar


def test_an_imported_bag_replays_as_its_file_without_a_parameter_file(files, tmp_path, capsys):
    from sss_canonical_ros.io.bags import open_bag
    from sss_canonical_ros.io.sonar_metadata import read_sonar_metadata

    src = files / "nadir.xtf"
    assert main(["import-xtf", str(src), "-o", str(tmp_path / "bag"), "-q"]) == 0
    meta = read_sonar_metadata(tmp_path / "bag")
    assert meta["beam_width_deg"] == 90.0 and meta["depression_deg"] == 30.0
    assert meta["slant_resolution"] == pytest.approx(next(read_xtf(src)).slant_resolution)
    with open_bag(tmp_path / "bag") as bag:
        assert bag.topics["/altitude"].msgtype == "sensor_msgs/msg/Range"
    for name, source in (("bag", tmp_path / "bag"), ("xtf", src)):
        assert main(["replay", str(source), "-o", str(tmp_path / f"out_{name}"), "--npz",
                     str(tmp_path / f"{name}.npz"), "-q"]) == 0
    with np.load(tmp_path / "bag.npz") as a, np.load(tmp_path / "xtf.npz") as b:
        np.testing.assert_array_equal(a["canonical"], b["canonical"])
        np.testing.assert_array_equal(a["altitudes"], b["altitudes"])
        sources = json.loads(str(a["params"]))["parameter_sources"]
    assert sources["beam_width_deg"] == "bag metadata"
    assert sources["slant_resolution"] == "bag metadata"
