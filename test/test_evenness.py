"""The evenness metric and ``sss-canonical evenness``, on synthetic rows and the XTF."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.core import make_ground_grid
from sss_canonical_ros.evaluation.evenness import LAWS, AngleProfile, measure_evenness
from sss_canonical_ros.io.survey import SurveySource


def test_a_flat_waterfall_scores_zero_and_an_angle_ramp_its_own_cv():
    grid = make_ground_grid(0.05, 30.0)
    alts = np.full(10, 5.0)
    profile = AngleProfile(grid, 30.0)
    profile.add(np.full((10, grid.width), 3.0, dtype=np.float32), alts)
    assert profile.coefficient_of_variation == pytest.approx(0.0, abs=1e-7)
    # Intensity = incidence angle in degrees: each bin's mean is its mean angle.
    angle = np.degrees(np.arctan(np.abs(grid.display_offsets) / 5.0))
    ramp = AngleProfile(grid, 30.0)
    ramp.add(np.tile(angle, (10, 1)), alts)
    means = ramp.means
    assert np.all((means >= ramp.edges[:-1]) & (means < ramp.edges[1:]))
    assert ramp.coefficient_of_variation == pytest.approx(means.std() / means.mean())


def test_nan_bins_and_angles_outside_the_bins_are_left_out():
    grid = make_ground_grid(0.1, 20.0)
    rows = np.full((2, grid.width), 1.0)
    rows[:, : grid.n_bins] = np.nan  # no port data at all
    profile = AngleProfile(grid, 40.0, high_deg=60.0)
    profile.add(rows, np.array([4.0, 4.0]))
    assert profile.edges.tolist() == [40.0, 45.0, 50.0, 55.0, 60.0]
    np.testing.assert_allclose(profile.means, 1.0)


def test_on_the_real_survey_adaptive_is_flat_and_beats_every_fixed_law(xtf_path):
    # recorded altitudes
    report = measure_evenness(SurveySource(xtf_path, {"altitude_source": "topic"}))
    assert list(report.cv) == list(LAWS)
    assert report.pings_used == 460 and report.skipped == {"no_altitude": 1}
    # The fixed laws as measured with the transform of docs/spec.md.
    expected = {"none": 0.31, "cos": 0.44, "cot": 0.55, "cos2": 0.92}
    for law, cv in expected.items():
        assert report.cv[law] == pytest.approx(cv, abs=0.01), law
    assert report.cv["adaptive"] <= 0.05
    assert report.cv["adaptive"] < min(expected.values())
    assert report.angle_edges_deg[0] == 30.0 and report.angle_edges_deg[-1] == 85.0


def test_the_command_writes_json_and_a_plot_and_refuses_to_overwrite(xtf_path, tmp_path, capsys):
    out, png = tmp_path / "even.json", tmp_path / "even.png"
    assert main(["evenness", str(xtf_path), "-p", "adaptive_window:=20", "--json", str(out),
                 "--png", str(png)]) == 0
    text = capsys.readouterr().out
    assert "adaptive" in text and "cos2" in text
    data = json.loads(out.read_text())
    assert set(data["cv"]) == set(LAWS)
    assert data["parameters"]["adaptive_window"] == 20
    assert all(math.isfinite(v) for v in data["cv"].values())
    assert png.stat().st_size > 1000
    before = out.read_text()
    assert main(["evenness", str(xtf_path), "--json", str(out)]) == 1
    assert "refusing to overwrite" in capsys.readouterr().err
    assert out.read_text() == before


def test_the_command_reports_bad_input_in_one_line(tmp_path, capsys):
    assert main(["evenness", str(tmp_path / "missing.xtf")]) == 1
    assert main(["evenness", str(tmp_path), "-p", "adaptive_window:=0"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "adaptive_window must be in" in err[1]


def test_a_bag_gives_the_numbers_of_its_xtf(xtf_path, tmp_path):
    from sss_canonical_ros.io.parameter_file import load_parameter_file

    bag = tmp_path / "survey"
    assert main(["import-xtf", str(xtf_path), "-o", str(bag), "-q"]) == 0
    params = load_parameter_file(tmp_path / "survey.params.yaml")
    from_bag = measure_evenness(SurveySource(bag, params))
    from_xtf = measure_evenness(xtf_path)
    assert from_bag.pings_used == from_xtf.pings_used
    for law in LAWS:
        assert from_bag.cv[law] == pytest.approx(from_xtf.cv[law], rel=1e-6), law
