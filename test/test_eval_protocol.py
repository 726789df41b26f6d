"""The authors' evaluation protocol: 8 bits, OpenCV histograms, orientation of turned pairs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation import PatchPair, load_pair, save_pair
from sss_canonical_ros.evaluation.descriptors import opencv_available
from sss_canonical_ros.evaluation.metrics import (
    chi_square_alt,
    common_width_correlation,
    correlation,
    kl_div_opencv,
    opencv_histogram,
)
from sss_canonical_ros.evaluation.orientation import (
    keypoint_rotation_deg,
    orient_pair,
    pair_rotation_deg,
    transform_rotation_deg,
    turn_patch,
)
from sss_canonical_ros.evaluation.protocol import (
    CorrelationPatches,
    HistogramPixels,
    Protocol,
    to_8bit,
)
from sss_canonical_ros.evaluation.report import EvaluationOptions, evaluate_pairs, score_pair
from sss_canonical_ros.sim import SurveyOptions, simulate_survey
from sss_canonical_ros.sim.pairs import survey_pairs

TINY = dict(lines=3, pings=240, samples=512, slant_range=30.0, line_spacing=15.0,
            altitudes=(4.0, 6.0, 8.0), set_pings=30, set_width=4.0, blocks=10,
            keypoints_per_set=10, pair_margin=35)
needs_cv2 = pytest.mark.skipif(not opencv_available(), reason="OpenCV is not installed")


@pytest.fixture(scope="module")
def sim_pairs():
    """``{method: {name: pair}}`` of a tiny simulated survey (raw and every law)."""
    return survey_pairs(simulate_survey(SurveyOptions(**TINY, seed=5)))


def turned(pairs: dict[str, PatchPair]) -> dict[str, PatchPair]:
    """Every pair with patch 2 turned by 180 degrees, as a line run the other way sees it."""
    out = {}
    for name, p in pairs.items():
        image2, kps2, _ = turn_patch(p.image2, p.keypoints2)
        out[name] = PatchPair(p.image1, image2, p.keypoints1, kps2)
    return out


def rotation(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


# -- 8 bits and histograms --------------------------------------------------------------------


def test_to_8bit_clips_at_the_factor_times_the_mean_then_min_max():
    image = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 45.0]])  # mean 10
    out = to_8bit(image, clip=2.1)  # clipped at 21
    assert out.dtype == np.uint8
    expected = ((np.minimum(image, 21.0) - 1.0) * (255.0 / 20.0)).astype(np.uint8)
    np.testing.assert_array_equal(out, expected)
    assert out.max() == 255 and out.min() == 0
    # non-finite pixels count as 0 and stay out of the mean
    with_nan = to_8bit(np.array([[np.nan, 2.0], [4.0, 6.0]]), clip=3.0)
    np.testing.assert_array_equal(with_nan, [[0, 85], [170, 255]])
    assert not to_8bit(np.full((2, 2), 7.0), clip=2.0).any()


@needs_cv2
def test_to_8bit_is_the_authors_cv2_normalize():
    import cv2

    rng = np.random.default_rng(3)
    image = rng.gamma(1.0, 2.0, (40, 30))
    clipped = np.clip(image / image.mean(), 0, 2.1) * image.mean()  # their outlier_removal
    theirs = cv2.normalize(clipped, None, 0, 255, cv2.NORM_MINMAX).astype("uint8")
    np.testing.assert_array_equal(to_8bit(image, 2.1), theirs)


@needs_cv2
@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 40))
def test_histograms_and_distances_are_opencvs(seed, rows, cols):
    import cv2

    rng = np.random.default_rng(seed)
    a = rng.integers(0, 256, (rows, cols)).astype(np.uint8)
    b = (rng.random((rows, cols)) ** 3 * 256).astype(np.uint8)
    ha, hb = (cv2.calcHist([x], [0], None, [256], [0, 255]) for x in (a, b))
    np.testing.assert_array_equal(opencv_histogram(a), ha.ravel())
    assert chi_square_alt(opencv_histogram(a), opencv_histogram(b)) == pytest.approx(
        cv2.compareHist(ha, hb, cv2.HISTCMP_CHISQR_ALT), rel=1e-9, abs=1e-9)
    assert kl_div_opencv(opencv_histogram(a), opencv_histogram(b)) == pytest.approx(
        cv2.compareHist(ha, hb, cv2.HISTCMP_KL_DIV), rel=1e-9, abs=1e-9)


@needs_cv2
def test_first_row_histogram_is_what_the_authors_call_measured():
    import cv2

    rng = np.random.default_rng(4)
    image8 = rng.integers(0, 256, (20, 30)).astype(np.uint8)
    theirs = cv2.calcHist(image8, [0], None, [256], [0, 255]).ravel()  # the 2-D array itself
    np.testing.assert_array_equal(theirs, opencv_histogram(image8[0]))
    assert theirs.sum() < opencv_histogram(image8).sum()


# -- orientation ------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(st.floats(-179.0, 179.0), st.integers(0, 2**32 - 1))
def test_keypoint_rotation_recovers_the_turn(angle, seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 50, (8, 2))  # (column, row)
    q = (p - 25.0) @ rotation(-angle).T + rng.uniform(-100, 100, 2)  # p = R(angle) q + t
    fitted = keypoint_rotation_deg(p[:, ::-1], q[:, ::-1])
    assert math.isclose(((fitted - angle + 180) % 360) - 180, 0.0, abs_tol=1e-6)


def test_transform_rotation_is_that_of_patch_2_in_patch_1():
    t1 = np.array([[0.1, 0.0, 5.0], [0.0, 0.1, 7.0]])
    for angle in (0.0, 45.0, 135.0, -170.0):
        t2 = np.column_stack([0.1 * rotation(angle), [1.0, 2.0]])
        assert transform_rotation_deg(t1, t2) == pytest.approx(angle)


def test_turn_patch_keeps_keypoints_on_their_pixels_and_world_points():
    rng = np.random.default_rng(1)
    image = rng.random((7, 5))
    kps = np.array([[0.0, 0.0], [6.0, 4.0], [2.0, 3.0]])
    t = np.array([[0.2, 0.05, 100.0], [-0.05, 0.2, 200.0]])
    image_t, kps_t, t_t = turn_patch(image, kps, t)
    r, c = kps.astype(int).T
    rt, ct = kps_t.astype(int).T
    np.testing.assert_array_equal(image_t[rt, ct], image[r, c])

    def world(tr, k):
        return (tr @ np.column_stack([k[:, 1], k[:, 0], np.ones(len(k))]).T).T

    np.testing.assert_allclose(world(t_t, kps_t), world(t, kps))
    back, kps_back, t_back = turn_patch(image_t, kps_t, t_t)
    np.testing.assert_array_equal(back, image)
    np.testing.assert_allclose(kps_back, kps)
    np.testing.assert_allclose(t_back, t)


def test_orient_pair_turns_beyond_90_degrees_only():
    image = np.arange(20.0).reshape(4, 5)
    kp1 = np.array([[0.0, 0.0], [0.0, 4.0], [3.0, 1.0]])
    kp2 = np.array([3.0, 4.0]) - kp1  # turned by 180
    pair, was_turned = orient_pair(PatchPair(image, image[::-1, ::-1], kp1, kp2))
    assert was_turned
    np.testing.assert_array_equal(pair.image2, image)
    np.testing.assert_allclose(pair.keypoints2, kp1)
    # a 60 degree difference is left alone
    q = (kp1[:, ::-1] - 2.0) @ rotation(-60.0).T + 2.0
    pair, was_turned = orient_pair(PatchPair(image, image, kp1, q[:, ::-1]))
    assert not was_turned and pair_rotation_deg(pair) == pytest.approx(60.0)
    # one keypoint says nothing: left alone
    assert not orient_pair(PatchPair(image, image, kp1[:1], kp2[:1]))[1]


def test_transforms_decide_over_the_keypoints():
    image = np.ones((4, 5))
    kp = np.array([[1.0, 1.0], [2.0, 3.0]])  # identical keypoints: 0 degrees by the fit
    t1 = np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    t2 = np.array([[-0.1, 0.0, 0.4], [0.0, -0.1, 0.3]])  # but the lines ran opposite ways
    pair = PatchPair(image, image, kp, kp, transform1=t1, transform2=t2)
    assert pair_rotation_deg(pair) == pytest.approx(180.0)
    assert orient_pair(pair)[1]


def test_pair_files_keep_transforms_lines_and_representation(tmp_path):
    image = np.ones((4, 5), dtype=np.float32)
    kp = np.array([[1.0, 1.0]])
    t = np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    pair = PatchPair(image, image, kp, kp, transform1=t, transform2=2 * t, line1="a.xtf",
                     line2="b.xtf", representation="raw")
    back = load_pair(save_pair(tmp_path / "p.npz", pair))
    np.testing.assert_allclose(back.transform2, 2 * t)
    assert (back.line1, back.line2, back.representation) == ("a.xtf", "b.xtf", "raw")
    plain = load_pair(save_pair(tmp_path / "q.npz", PatchPair(image, image, kp, kp)))
    assert plain.transform1 is None and plain.line1 is None
    with pytest.raises(EvaluationError, match="together"):
        PatchPair(image, image, kp, kp, transform1=t)
    with pytest.raises(EvaluationError, match=r"\(2, 3\)"):
        PatchPair(image, image, kp, kp, transform1=t[:, :2], transform2=t)
    with pytest.raises(EvaluationError, match="representation"):
        PatchPair(image, image, kp, kp, representation="sonar")


# -- turned pairs score as their upright originals --------------------------------------------


@pytest.mark.parametrize("protocol", list(Protocol))
def test_turned_pairs_score_as_the_upright_ones(sim_pairs, protocol):
    # The correlation of the turned patches: what legacy does, and the paper protocol's option.
    options = EvaluationOptions(protocol, correlation=CorrelationPatches.TURNED)
    for method in ("raw", "cos2"):
        kind = "raw" if method == "raw" else "canonical"
        upright = evaluate_pairs(method, sim_pairs[method], None, options, kind)
        turn = evaluate_pairs(method, turned(sim_pairs[method]), None, options, kind)
        assert all(p.turned for p in turn.pairs) and not any(p.turned for p in upright.pairs)
        for a, b in zip(upright.pairs, turn.pairs, strict=True):
            assert b.correlation == pytest.approx(a.correlation, rel=1e-12)
            assert b.chi_square == pytest.approx(a.chi_square, rel=1e-12)
            assert b.kl_divergence == pytest.approx(a.kl_divergence, rel=1e-12)
            if opencv_available():
                assert (b.sift.total, b.sift.correct) == (a.sift.total, a.sift.correct)
                assert (b.orb.total, b.orb.correct) == (a.orb.total, a.orb.correct)


@needs_cv2
def test_without_the_turn_sift_loses_the_matches(sim_pairs, monkeypatch):
    import sss_canonical_ros.evaluation.report as report

    pairs = turned(sim_pairs["cos2"])
    oriented = evaluate_pairs("cos2", pairs)
    monkeypatch.setattr(report, "orient_pair", lambda p: (p, False))
    as_is = evaluate_pairs("cos2", pairs)
    assert oriented.accuracy("sift") > 0.9
    assert as_is.matches("sift")[1] < oriented.matches("sift")[1] / 2


def test_paper_protocol_clips_raw_and_canonical_differently(sim_pairs):
    name, pair = next(iter(sim_pairs["cos2"].items()))
    tight = EvaluationOptions(clip_canonical=1.0, clip_raw=3.0)
    a = score_pair(name, pair, False, tight, "canonical")
    b = score_pair(name, pair, False, tight, "raw")
    assert a.chi_square != b.chi_square
    with pytest.raises(EvaluationError, match="positive"):
        EvaluationOptions(clip_raw=0.0)
    first = EvaluationOptions(histogram=HistogramPixels.FIRST_ROW)
    assert EvaluationOptions().histogram is HistogramPixels.PATCH  # the default
    row = score_pair(name, pair, False, first)
    whole = score_pair(name, pair, False)
    assert row.chi_square > 1.0  # counts of one row
    assert whole.chi_square < 2.0  # every pixel as a distribution: at most 2


# -- the correlation as the authors' correlation(patch) computes it ---------------------------


def test_paper_correlation_is_of_the_patches_as_stored(sim_pairs):
    """The authors correlate the stored images (turning patch 2 only for the descriptors):
    a pair stored turned correlates as its stored images do, not as the upright pair."""
    pairs = turned(sim_pairs["cos2"])
    paper = evaluate_pairs("cos2", pairs, False)
    upright = evaluate_pairs("cos2", sim_pairs["cos2"], False)
    option = evaluate_pairs("cos2", pairs, False,
                            EvaluationOptions(correlation=CorrelationPatches.TURNED))
    assert paper.options.correlation_patches is CorrelationPatches.AS_STORED
    differ = 0
    for p, u, o, pair in zip(paper.pairs, upright.pairs, option.pairs, pairs.values(),
                             strict=True):
        assert p.turned and o.turned
        assert p.correlation == pytest.approx(correlation(pair.image1, pair.image2), rel=1e-12)
        assert o.correlation == pytest.approx(u.correlation, rel=1e-12)
        differ += abs(p.correlation - u.correlation) > 1e-3
        # The turn still serves the descriptors and histograms.
        assert p.chi_square == pytest.approx(u.chi_square, rel=1e-12)
    assert differ == len(pairs)
    assert "correlation as stored" in paper.options.describe()
    assert "correlation of patch 2 turned" in EvaluationOptions(Protocol.LEGACY).describe()


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 8), st.integers(1, 8), st.integers(0, 2**31))
def test_common_width_correlation_crops_as_the_authors_do(rows, w1, w2, seed):
    rng = np.random.default_rng(seed)
    f, g = rng.random((rows, w1)) + 0.1, rng.random((rows, w2)) + 0.1
    w = min(w1, w2)
    expected = (f[:, :w] * g[:, :w]).sum() / np.sqrt((f[:, :w] ** 2).sum() * (g[:, :w] ** 2).sum())
    assert common_width_correlation(f, g) == pytest.approx(expected, rel=1e-12)


def test_evaluate_command_chooses_the_correlation(sim_pairs, tmp_path, capsys):
    for method in ("raw", "cos2"):
        for name, pair in turned(sim_pairs[method]).items():
            save_pair(tmp_path / method / f"{name}.npz", pair)
    runs = {}
    for extra in ([], ["--correlation", "turned"], ["--protocol", "legacy"]):
        out = tmp_path / f"{len(runs)}.json"
        assert main(["evaluate", str(tmp_path / "cos2"), "--baseline", str(tmp_path / "raw"),
                     "--no-descriptors", "--json", str(out), *extra]) == 0
        capsys.readouterr()
        summary = json.loads(out.read_text())["summary"]
        runs[" ".join(extra)] = (summary["correlation_patches"], summary["correlation_mean"])
    assert runs[""][0] == "as-stored"
    assert runs["--correlation turned"][0] == runs["--protocol legacy"][0] == "turned"
    # Both correlate the patches' own values once turned: one number.
    assert runs["--correlation turned"][1] == pytest.approx(runs["--protocol legacy"][1],
                                                            rel=1e-12)
    assert runs[""][1] < runs["--correlation turned"][1] - 0.05  # stored turned: unlike


# -- histograms of whole patches --------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(2, 3))
def test_whole_patch_distances_do_not_grow_with_the_pixel_count(seed, k):
    """The default histograms are distributions: a raw and a canonical patch of one seafloor
    have different pixel counts, which must not weigh in (the first-row counts do)."""
    rng = np.random.default_rng(seed)
    # Whole numbers, as a sonar records them: the mean (so the 8-bit scaling) is then exactly
    # that of the enlarged patch, and each pixel keeps its 8-bit value.
    image1, image2 = np.round(rng.gamma(4.0, 250.0, (2, 12, 16)))
    kps = np.array([[3.0, 4.0], [8.0, 10.0]])
    small = PatchPair(image1, image2, kps, kps)
    big = PatchPair(np.kron(image1, np.ones((k, k))), np.kron(image2, np.ones((k, k))),
                    kps * k, kps * k)
    a, b = score_pair("s", small, False), score_pair("b", big, False)
    assert b.chi_square == pytest.approx(a.chi_square, rel=1e-9)
    assert b.kl_divergence == pytest.approx(a.kl_divergence, rel=1e-9)
    rows = EvaluationOptions(histogram=HistogramPixels.FIRST_ROW)
    assert score_pair("b", big, False, rows).chi_square == pytest.approx(
        k * score_pair("s", small, False, rows).chi_square, rel=1e-9)
