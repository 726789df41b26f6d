"""Roll in the beam correction (docs/spec.md section 6.1) against the brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference import assert_matches, canonical_reference, transform_configs

from sss_canonical_ros.core import (
    CanonicalConfig,
    CanonicalTransform,
    beam_k,
    beam_pattern_at_depression,
    canonicalize,
    make_ground_grid,
)
from sss_canonical_ros.core.intensity import (
    SINGLE_PRECISION_LIMIT,
    beam_axis_coefficients,
    inverse_sinc4,
    side_depressions,
)

FIXED_LAWS = ("none", "cos", "cos2", "cot")


def _reference_for(row, h, cfg, roll):
    n = row.shape[0] // 2
    max_g = cfg.max_ground_range or cfg.first_sample_range + n * cfg.slant_resolution
    m = make_ground_grid(cfg.ground_resolution, max_g).n_bins
    return canonical_reference(
        row, h, roll_deg=roll, dr=cfg.slant_resolution, r0=cfg.first_sample_range,
        dg=cfg.ground_resolution, m=m, law=cfg.lambertian_law,
        beam_correction=cfg.beam_correction, beam_width_deg=cfg.beam_width_deg,
        depression_deg=cfg.depression_deg, nadir_angle_deg=cfg.nadir_angle_deg,
    )


configs = transform_configs(5.0)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(params=configs, n=st.integers(1, 200), altitude=st.floats(0.1, 40.0),
       roll=st.floats(-20.0, 20.0), seed=st.integers(0, 2**31))
def test_rolled_beam_matches_brute_force(params, n, altitude, roll, seed):
    cfg = CanonicalConfig(**params)
    row = np.random.default_rng(seed).uniform(0.0, 1000.0, 2 * n)
    assert_matches(canonicalize(row, altitude, cfg, roll=roll).astype(np.float64),
                    _reference_for(row, altitude, cfg, roll))


@settings(max_examples=30, deadline=None)
@given(params=configs, n=st.integers(2, 120), seed=st.integers(0, 2**31))
def test_chunk_with_rolls_equals_ping_by_ping(params, n, seed):
    cfg = CanonicalConfig(**params)
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, 65535, (6, 2 * n)).astype(np.uint16)
    alts = rng.uniform(0.5, 30.0, 6)
    rolls = rng.uniform(-5.0, 5.0, 6)
    rolls[1], rolls[4] = 0.0, np.nan  # level, and no attitude (level too)
    chunk = canonicalize(rows, alts, cfg, roll=rolls)
    for row, h, r, got in zip(rows, alts, rolls, chunk, strict=True):
        np.testing.assert_array_equal(got, canonicalize(row, h, cfg, roll=r))
    np.testing.assert_array_equal(chunk[4], canonicalize(rows[4], alts[4], cfg))


def test_level_roll_is_the_level_transform_bit_for_bit():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    rows = np.random.default_rng(3).integers(0, 4000, (4, 2048)).astype(np.uint16)
    level = canonicalize(rows, 7.0, cfg)
    for roll in (None, 0.0, np.zeros(4), np.full(4, np.nan)):
        np.testing.assert_array_equal(canonicalize(rows, 7.0, cfg, roll=roll), level)


def test_held_altitude_with_changing_roll_uses_each_roll():
    # The node holds one altitude for many pings while the roll changes: the cached geometry
    # must follow the roll (a fresh transform per ping is the truth).
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    rng = np.random.default_rng(4)
    t = CanonicalTransform(cfg)
    for roll in (0.0, 3.0, 3.0, -2.0, 0.0, np.nan, 4.5):
        row = rng.integers(0, 4000, 2048).astype(np.uint16)
        np.testing.assert_array_equal(t(row, 8.0, roll), CanonicalTransform(cfg)(row, 8.0, roll))


# Arguments anywhere in the beam, and a hair away from its nulls (x = j pi), where the single
# precision sine would lose its relative accuracy and the double precision one takes over.
_arguments = st.one_of(
    st.floats(-60.0, 60.0),
    st.builds(lambda j, e: j * np.pi + e, st.integers(-15, 15),
              st.sampled_from([0.0, 1e-12, -1e-9, 1e-6, -1e-4, 1e-3, 0.05, -0.3])),
)


@settings(max_examples=300, deadline=None)
@given(x=st.lists(_arguments, min_size=1, max_size=40))
def test_inverse_sinc4_holds_double_precision_to_3e_6(x):
    """1 / B = (x / sin x)^4 from the single precision sine where |x / sin x| <= 8 and the
    double precision one elsewhere: 3e-6 relative of the float64 formula everywhere."""
    xs = np.array(x)
    got = inverse_sinc4(xs)
    with np.errstate(divide="ignore", invalid="ignore"):
        want = np.where(xs == 0, 1.0, (xs / np.sin(xs)) ** 4)
    assert got.dtype == np.float64 and got.shape == xs.shape
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    finite = np.isfinite(want)
    assert np.all(np.abs(got[finite] / want[finite] - 1.0) <= 3e-6)
    # Past the limit the values are the double precision formula's own.
    far = finite & (np.abs(want) > SINGLE_PRECISION_LIMIT ** 4 * 1.01)
    np.testing.assert_allclose(got[far], want[far], rtol=1e-12)


def test_beam_axis_coefficients_are_k_cos_and_minus_k_sin_of_each_depression():
    d = side_depressions(30.0, np.array([0.0, 5.0, -3.5, np.nan, 40.0]))
    c = beam_axis_coefficients(d, 2.78)
    assert c.shape == (5, 2, 2)
    np.testing.assert_allclose(c[..., 0], 2.78 * np.cos(np.radians(d)), rtol=1e-15)
    np.testing.assert_allclose(c[..., 1], -2.78 * np.sin(np.radians(d)), rtol=1e-15)


def test_side_depressions_follow_rep103():
    d = side_depressions(30.0, np.array([5.0, -2.0, np.nan]))
    assert d.tolist() == [[25.0, 35.0], [32.0, 28.0], [30.0, 30.0]]


def test_bad_roll_is_refused():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    with pytest.raises(ValueError, match="roll"):
        canonicalize(np.ones((2, 100)), 3.0, cfg, roll=np.ones(3))
    with pytest.raises(ValueError, match="roll"):
        canonicalize(np.ones(100), 3.0, cfg, roll="level")


@pytest.mark.parametrize("roll", [-5.0, 2.5, 5.0])
def test_rolled_uniform_floor_comes_out_flat_and_balanced(roll):
    # A uniform floor seen by a rolled sonar: each side's intensity follows its own tilted beam.
    cfg = CanonicalConfig(slant_resolution=0.04, ground_resolution=0.07, lambertian_law="cos2")
    n, h = 1500, 8.0
    k = beam_k(cfg.beam_width_deg)
    r = (np.arange(n) + 0.5) * cfg.slant_resolution
    theta = np.arccos(np.clip(h / r, -1, 1))
    phi = np.degrees(np.pi / 2 - theta)
    sides = []
    for sign in (-1.0, 1.0):  # port then starboard
        b = beam_pattern_at_depression(phi, cfg.depression_deg + sign * roll, k)
        sides.append(np.where(r > h, 42.0 * b * np.cos(theta) ** 2, 0.0))
    row = np.concatenate([sides[0][::-1], sides[1]])
    m = canonicalize(row, h, cfg).shape[0] // 2
    rolled = canonicalize(row, h, cfg, roll=roll)
    ok = np.isfinite(rolled)
    assert np.abs(rolled[ok] / 42.0 - 1.0).max() < 1e-5
    level = canonicalize(row, h, cfg)
    port, starboard = np.nanmean(level[:m]), np.nanmean(level[m:])
    # The level model leaves the two sides off balance (and each uneven across range).
    assert abs(starboard / port - 1.0) > 0.05
    assert np.nanstd(level[m:]) / np.nanmean(level[m:]) > 0.01
