"""End to end: ``simulate`` writes a survey, ``evaluate`` scores it, ``figures`` draws it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.core.parameters import (
    config_from_parameters,
    validate_parameters,
)
from sss_canonical_ros.evaluation import opencv_available
from sss_canonical_ros.io.parameter_file import load_parameter_file
from sss_canonical_ros.sim import SurveyOptions, simulate_survey, write_survey

TINY = ["--lines", "3", "--pings", "240", "--samples", "512", "--range", "30",
        "--line-spacing", "15", "--altitudes", "4,6,8", "--blocks", "10", "--seed", "2"]
PAIR_KEYS = {"name", "turned", "correlation", "chi_square", "kl_divergence", "sift", "orb"}
SUMMARY_KEYS = {"n_pairs", "protocol", "histogram", "correlation_patches", "representation",
                "n_turned",
                "correlation_mean", "chi_square_mean", "kl_divergence_mean",
                "sift_accuracy", "orb_accuracy"}
METRICS = ("correlation", "chi_square", "kl_divergence", "sift", "orb")


@pytest.fixture(scope="module")
def survey_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "survey"
    assert main(["simulate", "-o", str(out), "--quiet", *TINY]) == 0
    return out


def test_simulate_writes_the_documented_folder(survey_dir):
    for name in ("params.yaml", "survey.yaml", "reflectivity.npy", "reflectivity.png",
                 "correspondences.csv"):
        assert (survey_dir / name).is_file(), name
    for method in ("raw", "none", "cos", "cos2", "cot"):
        names = sorted(p.name for p in (survey_dir / "pairs" / method).glob("*.npz"))
        assert names and names == sorted(
            p.name for p in (survey_dir / "pairs" / "raw").glob("*.npz"))
    params = validate_parameters(load_parameter_file(survey_dir / "params.yaml"))
    cfg = config_from_parameters(params)
    assert cfg.slant_resolution == pytest.approx(30.0 / 512)
    assert cfg.lambertian_law == "cos2" and cfg.max_ground_range == 30.0
    header = (survey_dir / "correspondences.csv").read_text().splitlines()[0]
    assert header == ("set,line1,line2,ping,y,raw_column1,raw_column2,canonical_column1,"
                      "canonical_column2")


def test_correspondences_csv_is_the_survey_truth(survey_dir):
    import csv

    from sss_canonical_ros.sim.pairs import survey_keypoints

    survey = simulate_survey(SurveyOptions(lines=3, pings=240, samples=512, slant_range=30.0,
                                           line_spacing=15.0, altitudes=(4.0, 6.0, 8.0),
                                           blocks=10, seed=2))
    with (survey_dir / "correspondences.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(k.pings) for k in survey.keypoint_sets)
    kset = survey.keypoint_sets[-1]
    mine = [r for r in rows if r["set"] == kset.name]
    raw2, _ = survey_keypoints(survey, kset, kset.line2, canonical=False)
    can1, _ = survey_keypoints(survey, kset, kset.line1, canonical=True)
    np.testing.assert_allclose([float(r["raw_column2"]) for r in mine], raw2[:, 1], atol=1e-4)
    np.testing.assert_allclose([float(r["canonical_column1"]) for r in mine], can1[:, 1],
                               atol=1e-4)
    assert [int(r["ping"]) for r in mine] == kset.pings.tolist()


def test_bags_replay_to_the_simulated_pings(survey_dir):
    from sss_canonical_ros.io.survey import read_survey

    survey = simulate_survey(SurveyOptions(lines=3, pings=240, samples=512, slant_range=30.0,
                                           line_spacing=15.0, altitudes=(4.0, 6.0, 8.0),
                                           blocks=10, seed=2))
    line = survey.lines[1]
    pings = list(read_survey(survey_dir / "bags" / "line_1"))
    assert len(pings) == 240 and all(p.ok for p in pings)
    np.testing.assert_array_equal(np.stack([p.row for p in pings]), line.raw)
    np.testing.assert_allclose([p.altitude for p in pings], line.altitudes, rtol=1e-6)
    assert [p.stamp_ns for p in pings] == line.stamps_ns.tolist()


def test_simulate_refuses_a_non_empty_folder(survey_dir, tmp_path, capsys):
    before = (survey_dir / "params.yaml").read_bytes()
    assert main(["simulate", "-o", str(survey_dir), "--quiet", *TINY]) == 1
    assert "not empty" in capsys.readouterr().err
    assert (survey_dir / "params.yaml").read_bytes() == before
    assert main(["simulate", "-o", str(tmp_path / "x"), "--quiet", "--altitudes", "1,2"]) == 1
    assert "altitudes" in capsys.readouterr().err
    # --overwrite replaces a survey in place
    small = tmp_path / "small"
    opts = SurveyOptions(lines=2, pings=100, samples=256, slant_range=20.0, line_spacing=10.0,
                         altitudes=(4.0, 5.0), blocks=0, set_pings=20, pair_margin=30)
    write_survey(simulate_survey(opts), small)
    again = simulate_survey(opts.replace(seed=1, encoding="mono8"))
    write_survey(again, small, overwrite=True)
    from sss_canonical_ros.io.survey import read_survey

    rows = np.stack([p.row for p in read_survey(small / "bags" / "line_1")])
    assert rows.dtype == np.uint8
    np.testing.assert_array_equal(rows, again.lines[1].raw)


def test_evaluate_gives_the_documented_json(survey_dir, tmp_path, capsys):
    out = tmp_path / "cos2.json"
    assert main(["evaluate", str(survey_dir / "pairs" / "cos2"), "--baseline",
                 str(survey_dir / "pairs" / "raw"), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "TABLE I" in text and "TABLE II" in text
    doc = json.loads(out.read_text())
    assert set(doc) == {"pairs", "summary", "comparison"}
    assert set(doc["summary"]) == SUMMARY_KEYS
    n = doc["summary"]["n_pairs"]
    assert n == len(doc["pairs"]) == len(list((survey_dir / "pairs" / "cos2").glob("*.npz")))
    for pair in doc["pairs"]:
        assert set(pair) == PAIR_KEYS
        assert 0.0 < pair["correlation"] <= 1.0 and pair["chi_square"] >= 0
        if opencv_available():
            assert set(pair["sift"]) == {"total", "correct", "accuracy"}
    comp = doc["comparison"]
    assert comp["n_pairs"] == n and set(METRICS) <= set(comp)
    for metric in ("correlation", "chi_square", "kl_divergence"):
        assert set(comp[metric]) == {"proportion_improved", "average_improvement"}
    # The claim on a simulated survey: the canonical law the seafloor follows beats raw.
    assert comp["correlation"]["average_improvement"] > 0
    assert comp["correlation"]["proportion_improved"] > 0.5
    assert main(["evaluate", str(survey_dir / "pairs" / "cos2"), "--json", str(out)]) == 1
    assert "exists" in capsys.readouterr().err


def test_evaluate_a_survey_folder_ranks_the_simulated_law_first(survey_dir, tmp_path, capsys):
    out = tmp_path / "all.json"
    assert main(["evaluate", str(survey_dir / "pairs"), "--json", str(out),
                 "--no-descriptors"]) == 0
    assert "TABLE III: skipped" in capsys.readouterr().out
    methods = json.loads(out.read_text())["methods"]
    assert list(methods) == ["raw", "none", "cos", "cos2", "cot"]
    assert "comparison" not in methods["raw"]
    means = {m: v["summary"]["correlation_mean"] for m, v in methods.items()}
    assert all(means[law] > means["raw"] for law in ("none", "cos", "cos2", "cot"))
    assert max(means, key=means.get) == "cos2"
    # The legacy protocol's normalised 64-bin histograms rank the simulated law first too; the
    # paper protocol's count histograms of min-max 8-bit images are too noisy on one tiny pair.
    legacy = tmp_path / "legacy.json"
    assert main(["evaluate", str(survey_dir / "pairs"), "--json", str(legacy),
                 "--no-descriptors", "--protocol", "legacy"]) == 0
    methods = json.loads(legacy.read_text())["methods"]
    chi = {m: v["summary"]["chi_square_mean"] for m, v in methods.items()}
    assert min(chi, key=chi.get) == "cos2"
    assert {v["summary"]["protocol"] for v in methods.values()} == {"legacy"}


def test_evaluate_bad_input(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path)]) == 1
    assert "no .npz" in capsys.readouterr().err


def test_figures_of_a_simulated_bag_and_of_pairs(survey_dir, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "figs"
    assert main(["figures", str(survey_dir / "bags" / "line_0"), "--params",
                 str(survey_dir / "params.yaml"), "--pairs", str(survey_dir / "pairs"),
                 "-o", str(out)]) == 0
    fig5 = Image.open(out / "fig5_line_0.png")
    assert fig5.height > 100 and fig5.width > 4 * 100
    pair_png = next(out.glob("pair_*.png"))
    assert Image.open(pair_png).height > 5 * 50  # one row per method
    # without the parameters a plain Image bag does not say its slant resolution
    assert main(["figures", str(survey_dir / "bags" / "line_0"), "-o", str(out)]) == 1
    assert "slant_resolution" in capsys.readouterr().err


def test_figures_of_the_real_xtf(xtf_path, tmp_path):
    from PIL import Image

    assert main(["figures", str(xtf_path), "-o", str(tmp_path), "--max-pings", "200"]) == 0
    picture = np.asarray(Image.open(tmp_path / "fig5_scotsman-iver2.png"))
    assert picture.ndim == 3 and picture.std() > 10  # an RGBA figure


def test_evaluate_without_opencv_says_so_and_skips_descriptors(survey_dir, tmp_path, capsys,
                                                               monkeypatch):
    import sss_canonical_ros.commands.evaluate as command

    monkeypatch.setattr(command, "opencv_available", lambda: False)
    out = tmp_path / "e.json"
    assert main(["evaluate", str(survey_dir / "pairs" / "raw"), "--json", str(out)]) == 0
    captured = capsys.readouterr()
    assert "OpenCV is not installed" in captured.err and "TABLE III: skipped" in captured.out
    doc = json.loads(out.read_text())
    assert doc["pairs"][0]["sift"] is None and doc["summary"]["orb_accuracy"] is None


def test_simulate_warns_when_it_makes_no_pairs(tmp_path, capsys):
    # The options docs/evaluation.md once gave: one keypoint set, no whole window, no pair.
    args = ["--lines", "3", "--pings", "240", "--samples", "512", "--range", "30", "--seed", "2"]
    assert main(["simulate", "-o", str(tmp_path / "none"), "--quiet", *args]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("simulate: warning: no patch pairs were made"), err
    assert (tmp_path / "none" / "bags" / "line_2" / "metadata.yaml").is_file()  # the survey
    assert main(["simulate", "-o", str(tmp_path / "skip"), "--quiet", "--no-pairs", *args]) == 0
    assert capsys.readouterr().err == ""  # asked for no pairs: nothing to warn about


@pytest.mark.slow
def test_the_documented_example_makes_pairs_and_evaluates(tmp_path, capsys):
    # docs/evaluation.md, section Example (the make demo survey).
    out = tmp_path / "sim"
    assert main(["simulate", "-o", str(out), "--quiet", "--lines", "3", "--pings", "800",
                 "--samples", "1024", "--seed", "7"]) == 0
    assert capsys.readouterr().err == ""
    assert len(list((out / "pairs" / "cos2").glob("*.npz"))) >= 20
    assert main(["evaluate", str(out / "pairs"), "--no-descriptors"]) == 0
    assert "TABLE II" in capsys.readouterr().out
