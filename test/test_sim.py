"""The survey simulator: options, determinism, the forward model against the core, truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sss_canonical_ros.core import CanonicalTransform, ground_range
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.sim import SurveyOptions, canonical_config, simulate_survey
from sss_canonical_ros.sim.forward import (
    footprint_means,
    intensity_gain,
    simulate_line,
    visible,
)
from sss_canonical_ros.sim.pairs import survey_keypoints
from sss_canonical_ros.sim.seafloor import Seafloor

TINY = dict(lines=3, pings=240, samples=512, slant_range=30.0, line_spacing=15.0,
            altitudes=(4.0, 6.0, 8.0), set_pings=30, set_width=4.0, blocks=10,
            keypoints_per_set=10, pair_margin=35)


@pytest.fixture(scope="module")
def survey():
    return simulate_survey(SurveyOptions(**TINY, seed=3))


@pytest.fixture(scope="module")
def clean_survey():
    """No speckle, no blocks: only the texture, so both lines must see the same values."""
    return simulate_survey(SurveyOptions(**{**TINY, "blocks": 0}, speckle_looks=0, seed=4,
                                         encoding="32FC1"))


def test_same_seed_same_survey_other_seed_other(survey):
    again = simulate_survey(SurveyOptions(**TINY, seed=3))
    other = simulate_survey(SurveyOptions(**TINY, seed=5))
    for a, b, c in zip(survey.lines, again.lines, other.lines, strict=True):
        assert a.raw.dtype == np.uint16 and a.raw.shape == (240, 1024)
        np.testing.assert_array_equal(a.raw, b.raw)
        np.testing.assert_array_equal(a.altitudes, b.altitudes)
        assert not np.array_equal(a.raw, c.raw)
    np.testing.assert_array_equal(survey.seafloor.reflectivity, again.seafloor.reflectivity)
    assert [k.name for k in survey.keypoint_sets] == [k.name for k in again.keypoint_sets]


def test_lines_stamps_and_altitude_profiles(survey):
    opts = survey.options
    for i, line in enumerate(survey.lines):
        assert line.offset == pytest.approx(15.0 * i)
        assert np.all(np.diff(line.stamps_ns) == round(opts.ping_interval * 1e9))
        assert abs(line.altitudes.mean() - opts.line_altitudes[i]) < 0.2
        assert line.altitudes.max() - line.altitudes.min() == pytest.approx(2.0, abs=0.05)
    assert survey.lines[1].stamps[0] > survey.lines[0].stamps[-1]
    ramp = simulate_survey(SurveyOptions(**{**TINY, "lines": 1, "altitudes": (5.0,), "blocks": 0},
                                         altitude_profile="ramp"))
    np.testing.assert_allclose(ramp.lines[0].altitudes[[0, -1]], [4.0, 6.0])


@pytest.mark.parametrize(
    "change, words",
    [
        ({"lines": 0}, "lines"),
        ({"law": "cos3"}, "law"),
        ({"altitudes": (4.0, 6.0)}, "altitudes"),
        ({"altitudes": (0.4, 6.0, 8.0)}, "altitude"),
        ({"altitudes": (4.0, 6.0, 20.0)}, "slant_range"),
        ({"beam_width_deg": 180.0}, "beam_width_deg"),
        ({"speckle_looks": -1.0}, "speckle_looks"),
        ({"encoding": "bgr8"}, "encoding"),
        ({"slant_range": float("nan")}, "slant_range"),
    ],
)
def test_bad_options_say_what_is_wrong(change, words):
    with pytest.raises(SimulationError, match=words):
        SurveyOptions(**{**TINY, **change})


def test_footprint_means_by_hand():
    values = np.array([[1.0, 2.0, 3.0]])
    edges = np.array([[0.0, 0.0, 0.5, 2.0, 3.0, 4.0]])
    # [0,0] empty; [0,.5] in cell 0; [.5,2] = (.5*1 + 1*2)/1.5; [2,3] cell 2; beyond: 0.
    np.testing.assert_allclose(footprint_means(values, 1.0, edges),
                               [[0.0, 1.0, 2.5 / 1.5, 3.0, 0.0]])


def test_block_casts_the_shadow_of_its_height():
    h, height_m, res = 10.0, 2.0, 0.1
    z = np.zeros((1, 400))
    z[0, 100:110] = height_m  # block from 10 m to 11 m of ground range
    lit = visible(z, np.array([[h]]), res)[0]
    g = res * (np.arange(400) + 0.5)
    end = 11.0 * h / (h - height_m)  # the ray over the block's far top edge lands here
    assert lit[g < 10.0].all() and lit[100:110].all()
    assert not lit[(g > 11.0) & (g < end - res)].any()
    assert lit[g > end + res].all()


def test_forward_model_is_what_the_core_divides_out():
    """Uniform reflectivity, no speckle: raw / (B L) from the core's stages is flat."""
    opts = SurveyOptions(**{**TINY, "lines": 1, "altitudes": (6.0,), "blocks": 0},
                         altitude_profile="constant", speckle_looks=0, encoding="32FC1")
    rows, cols = 50, 1300
    floor = Seafloor(np.ones((rows, cols), np.float32), np.zeros((rows, cols), np.float32),
                     0.1, opts.map_resolution, -32.5)
    alt = np.full(rows, 6.0)
    raw = simulate_line(floor, floor.column_of(0.0), alt, opts, np.random.default_rng(0))
    stages = CanonicalTransform(canonical_config(opts)).stages(raw, alt)
    n = opts.samples
    r = (np.arange(n) + 0.5) * opts.slant_resolution
    theta = np.degrees(np.arccos(np.clip(6.0 / r, -1, 1)))
    keep = (theta > 32.0) & (theta < 75.0)
    starboard = np.median(stages.angle_corrected[:, n:], axis=0)[keep]
    port = np.median(stages.angle_corrected[:, :n][:, ::-1], axis=0)[keep]
    gain = intensity_gain(opts)
    # The only difference left is the additive noise floor (a few per mille at far range).
    np.testing.assert_allclose(starboard / gain, 1.0, rtol=0.02)
    np.testing.assert_allclose(port / gain, 1.0, rtol=0.02)


def _y_from_raw(column, n, dr, h, offset):
    starboard = column >= n
    u = np.where(starboard, column - n, n - 1 - column)
    g = ground_range((u + 0.5) * dr, h)
    return offset + np.where(starboard, g, -g)


def test_truth_lands_on_one_map_location_in_both_lines(survey):
    opts = survey.options
    grid = CanonicalTransform(canonical_config(opts)).grid
    assert survey.keypoint_sets, "a tiny survey still has keypoint sets"
    sides_seen = set()
    for kset in survey.keypoint_sets:
        ys = []
        for line in (kset.line1, kset.line2):
            ln = survey.lines[line]
            can, _ = survey_keypoints(survey, kset, line, canonical=True)
            raw, sides = survey_keypoints(survey, kset, line, canonical=False)
            sides_seen.add(sides[0] > 0)
            # canonical: the core grid's own across-track position of each bin centre
            y_can = ln.offset + np.interp(can[:, 1], np.arange(grid.width), grid.display_offsets)
            y_raw = _y_from_raw(raw[:, 1], opts.samples, opts.slant_resolution,
                                ln.altitudes[kset.pings], ln.offset)
            np.testing.assert_allclose(y_can, kset.y, atol=opts.ground_resolution)
            np.testing.assert_allclose(y_raw, kset.y, atol=opts.ground_resolution)
            ys.append(y_can)
        np.testing.assert_allclose(ys[0], ys[1], atol=opts.ground_resolution)
    assert sides_seen == {True, False}


def test_truth_picks_the_same_seafloor_in_the_images(clean_survey):
    """Canonical (and raw) values at corresponding keypoints agree; one bin off, they do not."""
    s = clean_survey
    canon = [CanonicalTransform(canonical_config(s.options))(ln.raw, ln.altitudes)
             for ln in s.lines]

    def values(kset, line, shift=0):
        kp, _ = survey_keypoints(s, kset, line, canonical=True)
        rows = kp[:, 0].astype(int)
        cols = np.rint(kp[:, 1]).astype(int) + shift
        return canon[line][rows, cols]

    def spread(shift):
        d = [np.abs(values(k, k.line1) / values(k, k.line2, shift) - 1)
             for k in s.keypoint_sets]
        return float(np.median(np.concatenate(d)))

    assert spread(0) < 0.05
    assert spread(20) > 3 * spread(0)


def test_gain_keeps_the_raw_inside_full_scale(survey):
    for line in survey.lines:
        assert (line.raw == 65535).mean() < 1e-3
        assert line.raw.mean() > 300
    assert math.isfinite(survey.gain) and survey.gain > 0
