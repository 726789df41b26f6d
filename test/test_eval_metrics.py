"""The paper's metrics against hand-computed values, patch pairs, and the comparison."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation import (
    Evaluation,
    PairScores,
    PatchPair,
    chi_square,
    compare,
    correlation,
    extract_pair,
    format_tables,
    intensity_histograms,
    kl_divergence,
    load_pair,
    save_pair,
)
from sss_canonical_ros.evaluation.descriptors import MatchResult, match_keypoints
from sss_canonical_ros.evaluation.metrics import histogram_range


def test_correlation_is_the_papers_formula_without_mean_subtraction():
    f = np.array([[1.0, 2.0], [3.0, 4.0]])
    g = np.array([[2.0, 0.0], [1.0, 1.0]])
    # sum FG = 2 + 0 + 3 + 4 = 9; sum F^2 = 30; sum G^2 = 6
    assert correlation(f, g) == pytest.approx(9.0 / math.sqrt(180.0))
    assert correlation(f, 3.0 * f) == pytest.approx(1.0)  # scale-free
    assert correlation(f, f + 10.0) < 1.0  # but an offset counts: no mean is subtracted


def test_correlation_counts_non_finite_pixels_as_zero():
    f = np.array([[1.0, np.nan], [3.0, np.inf]])
    g = np.array([[2.0, 5.0], [1.0, 1.0]])
    # as f = [[1, 0], [3, 0]]: sum FG = 5; sum F^2 = 10; sum G^2 = 31
    assert correlation(f, g) == pytest.approx(5.0 / math.sqrt(310.0))
    assert math.isnan(correlation(np.zeros((2, 2)), g))


def test_histograms_share_one_range_and_sum_to_one():
    f = np.array([0.0, 1.0, 2.0, 3.0])
    g = np.array([0.5, 0.5, np.nan, 9.0])
    h1, h2 = intensity_histograms(f, g, bins=4, value_range=(0.0, 4.0))
    np.testing.assert_allclose(h1, [0.25, 0.25, 0.25, 0.25])
    np.testing.assert_allclose(h2, [2 / 3, 0.0, 0.0, 1 / 3])  # NaN dropped, 9 clipped to the end
    lo, hi = histogram_range(f, g)
    assert lo == 0.0 and 3.0 < hi <= 9.0


def test_chi_square_and_kl_by_hand():
    h1 = np.array([0.5, 0.5, 0.0])
    h2 = np.array([0.25, 0.25, 0.5])
    # 2 * (0.0625/0.75 + 0.0625/0.75 + 0.25/0.5)
    assert chi_square(h1, h2) == pytest.approx(2 * (2 * 0.0625 / 0.75 + 0.5))
    assert kl_divergence(h1, h2) == pytest.approx(math.log(2.0), rel=1e-9)
    assert chi_square(h1, h1) == 0.0 and kl_divergence(h1, h1) == pytest.approx(0.0)
    # An empty bin in H2 under mass of H1: large but finite thanks to the epsilon.
    assert 10 < kl_divergence(h2, h1) < 30


def test_extract_pair_same_window_in_both_images_and_one_side_only():
    rng = np.random.default_rng(0)
    a, b = rng.random((100, 80)), rng.random((100, 80))
    kp1 = np.array([[20.0, 50.0], [30.0, 60.0]])
    kp2 = np.array([[25.0, 45.0], [40.0, 52.0]])  # a taller, narrower box
    pair = extract_pair(a, b, kp1, kp2, (40, 80), (40, 80), margin=5)
    assert pair.image1.shape == pair.image2.shape == (15 + 1 + 10, 10 + 1 + 10)
    for img, whole, kp_patch, kp in ((pair.image1, a, pair.keypoints1, kp1),
                                     (pair.image2, b, pair.keypoints2, kp2)):
        r, c = np.rint(kp_patch).astype(int).T
        np.testing.assert_array_equal(img[r, c], whole[kp[:, 0].astype(int),
                                                       kp[:, 1].astype(int)].astype(np.float32))
    # the window is moved to stay inside its side, never across the nadir
    pair = extract_pair(a, b, kp1 - [0, 8], kp2, (40, 80), (40, 80), margin=5)
    assert (pair.keypoints1[:, 1] >= 0).all()
    with pytest.raises(EvaluationError, match="side"):
        extract_pair(a, b, kp1 - [0, 20], kp2, (40, 80), (40, 80))


def test_pair_file_round_trip_and_bad_files(tmp_path):
    pair = PatchPair(np.ones((4, 5)), np.zeros((4, 5)), np.zeros((2, 2)), np.ones((2, 2)))
    path = save_pair(tmp_path / "p.npz", pair)
    back = load_pair(path)
    np.testing.assert_array_equal(back.image1, pair.image1)
    np.testing.assert_array_equal(back.keypoints2, pair.keypoints2)
    with pytest.raises(EvaluationError, match="exists"):
        save_pair(path, pair)
    np.savez(tmp_path / "bad.npz", image1=np.ones((4, 5)))
    with pytest.raises(EvaluationError, match="missing image2"):
        load_pair(tmp_path / "bad.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(EvaluationError, match="junk.npz"):
        load_pair(tmp_path / "junk.npz")
    with pytest.raises(EvaluationError, match="one shape"):
        PatchPair(np.ones((4, 5)), np.ones((5, 4)), np.zeros((2, 2)), np.ones((2, 2)))


def _ev(name, corr, chi, kl, sift=None):
    pairs = tuple(
        PairScores(f"p{i}", c, x, k, None if sift is None else MatchResult(*sift[i], ()),
                   None if sift is None else MatchResult(*sift[i], ()))
        for i, (c, x, k) in enumerate(zip(corr, chi, kl, strict=True))
    )
    return Evaluation(name, pairs, sift is not None)


def test_comparison_is_the_papers_rho_and_proportion():
    raw = _ev("raw", [0.5, 0.8], [2.0, 1.0], [4.0, 2.0], sift=[(4, 2), (4, 4)])
    new = _ev("cos2", [0.75, 0.7], [1.0, 2.0], [1.0, 1.0], sift=[(4, 3), (4, 4)])
    c = compare(new, raw)
    assert c.n_pairs == 2
    assert c.correlation.proportion_improved == 0.5
    assert c.correlation.average_improvement == pytest.approx((0.725 - 0.65) / 0.65)
    assert c.chi_square.average_improvement == pytest.approx(0.0)
    assert c.kl_divergence.proportion_improved == 1.0
    assert c.kl_divergence.average_improvement == pytest.approx((3.0 - 1.0) / 3.0)
    assert c.sift is not None and c.sift.proportion_improved == 0.5
    assert c.sift.average_improvement == pytest.approx((7 / 8 - 6 / 8) / (6 / 8))
    # The JSON's "comparison" object: the documented keys in this order, the same values.
    doc = c.to_dict()
    assert list(doc) == ["baseline", "n_pairs", "correlation", "chi_square", "kl_divergence",
                         "sift", "orb"]
    assert doc["baseline"] == "raw" and doc["sift"] == {
        "proportion_improved": 0.5, "average_improvement": pytest.approx(1 / 6)}
    assert compare(new, _ev("raw", [0.5, 0.8], [2.0, 1.0], [4.0, 2.0])).sift is None
    text = format_tables([("cos2", new)], ("raw", raw))
    assert "TABLE I" in text and "TABLE II" in text and "TABLE III" in text
    assert "0.7250 *" in text and "50.00%" in text
    with pytest.raises(EvaluationError, match="namesake"):
        compare(new, Evaluation("other", (PairScores("zz", 1, 1, 1),), False))


def test_descriptors_match_a_patch_with_itself():
    pytest.importorskip("cv2")
    rng = np.random.default_rng(1)
    image = np.kron(rng.random((30, 30)), np.ones((4, 4)))  # texture with 4 px blobs
    kps = np.column_stack([rng.uniform(35, 85, 12), rng.uniform(35, 85, 12)])
    for method in ("sift", "orb"):
        result = match_keypoints(image, image, kps, kps, method)
        assert result.total >= 10 and result.correct == result.total
    shuffled = match_keypoints(image, image, kps, kps[::-1], "sift")
    assert shuffled.correct < shuffled.total
