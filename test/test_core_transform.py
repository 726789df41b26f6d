"""The canonical transform against an independent brute-force implementation, and known values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference import (
    assert_matches,
    canonical_reference,
    k_by_bisection,
    transform_configs,
)

from sss_canonical_ros.core import (
    CanonicalConfig,
    CanonicalTransform,
    beam_k,
    beam_pattern_at_depression,
    canonicalize,
    make_ground_grid,
)

FIXED_LAWS = ("none", "cos", "cos2", "cot")


def _reference_for(row: np.ndarray, h: float, cfg: CanonicalConfig) -> np.ndarray:
    n = row.shape[0] // 2
    max_g = cfg.max_ground_range or cfg.first_sample_range + n * cfg.slant_resolution
    m = make_ground_grid(cfg.ground_resolution, max_g).n_bins
    return canonical_reference(
        row, h, dr=cfg.slant_resolution, r0=cfg.first_sample_range, dg=cfg.ground_resolution,
        m=m, law=cfg.lambertian_law, beam_correction=cfg.beam_correction,
        beam_width_deg=cfg.beam_width_deg, depression_deg=cfg.depression_deg,
        nadir_angle_deg=cfg.nadir_angle_deg,
    )


configs = transform_configs(0.0)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    params=configs,
    n=st.integers(1, 200),
    altitude=st.floats(0.1, 40.0),
    nan_fraction=st.sampled_from([0.0, 0.1, 0.5]),
    seed=st.integers(0, 2**31),
)
def test_matches_brute_force_overlap(params, n, altitude, nan_fraction, seed):
    cfg = CanonicalConfig(**params)
    rng = np.random.default_rng(seed)
    row = rng.uniform(0.0, 1000.0, 2 * n)
    row[rng.random(2 * n) < nan_fraction] = np.nan
    assert_matches(canonicalize(row, altitude, cfg).astype(np.float64),
                    _reference_for(row, altitude, cfg))


@settings(max_examples=40, deadline=None)
@given(params=configs, n=st.integers(2, 120), seed=st.integers(0, 2**31))
def test_chunk_equals_ping_by_ping(params, n, seed):
    cfg = CanonicalConfig(**params)
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, 65535, (5, 2 * n)).astype(np.uint16)
    alts = rng.uniform(0.5, 30.0, 5)
    alts[2] = np.nan
    chunk = canonicalize(rows, alts, cfg)
    for row, h, got in zip(rows, alts, chunk, strict=True):
        np.testing.assert_array_equal(got, canonicalize(row, h, cfg))
    assert np.isnan(chunk[2]).all()


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_input_types_agree(dtype):
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    row = np.random.default_rng(1).integers(0, 200, 2048).astype(dtype)
    got = canonicalize(row, 6.0, cfg)
    assert got.dtype == np.float32 and got.shape == (2 * 615,)
    assert_matches(got.astype(np.float64), _reference_for(row.astype(np.float64), 6.0, cfg))


def _render_uniform_floor(cfg: CanonicalConfig, n: int, h: float, reflectivity: float):
    """Raw ping of a uniform floor: I_j = R * B(phi_j) * L(theta_j), water column 0."""
    r = cfg.first_sample_range + (np.arange(n) + 0.5) * cfg.slant_resolution
    theta = np.arccos(np.clip(h / r, -1, 1))
    phi = np.degrees(np.pi / 2 - theta)
    b = beam_pattern_at_depression(phi, cfg.depression_deg, beam_k(cfg.beam_width_deg))
    lam = {"none": 1.0, "cos": np.cos(theta), "cos2": np.cos(theta) ** 2,
           "cot": 1 / np.tan(np.maximum(theta, 1e-12))}[cfg.lambertian_law]
    side = np.where(r > h, reflectivity * (b if cfg.beam_correction else 1.0) * lam, 0.0)
    return np.concatenate([side[::-1], side])


@pytest.mark.parametrize("law", FIXED_LAWS)
@pytest.mark.parametrize("beam_correction", [True, False])
def test_uniform_floor_comes_out_flat(law, beam_correction):
    cfg = CanonicalConfig(slant_resolution=0.04, ground_resolution=0.07, lambertian_law=law,
                          beam_correction=beam_correction, depression_deg=25.0)
    for h in (3.0, 7.5, 14.0):
        out = canonicalize(_render_uniform_floor(cfg, 1500, h, 42.0), h, cfg)
        covered = out[np.isfinite(out)]
        assert covered.size > 100
        spread = (covered.max() - covered.min()) / covered.mean()
        assert spread < 1e-5, (h, spread)
        assert abs(covered.mean() - 42.0) < 1e-3


def test_known_beam_values():
    assert abs(beam_k(60.0) - 2.78) < 0.01
    assert abs(beam_k(60.0) - k_by_bisection(60.0)) < 1e-9
    k = beam_k(60.0)
    assert beam_pattern_at_depression(30.0, 30.0, k) == 1.0
    for edge in (30.0 - 30.0, 30.0 + 30.0):
        one_way_db = 10 * math.log10(math.sqrt(float(beam_pattern_at_depression(edge, 30.0, k))))
        assert abs(one_way_db - (-3.0103)) < 1e-3


def test_nadir_zone_and_water_column_are_nan():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, max_ground_range=30.0)
    row = np.full(2000, 100.0)
    h = 8.0
    out = canonicalize(row, h, cfg)
    m = 600
    starboard, port = out[m:], out[:m][::-1]
    first = int(h * math.tan(math.radians(30.0)) / 0.05)  # the bin holding g_min
    for side in (starboard, port):
        assert np.isnan(side[:first]).all()
        assert np.isfinite(side[first + 1 : first + 50]).all()
    assert np.isnan(canonicalize(row, 31.0, cfg)).all()  # altitude beyond the 30 m range


def test_energy_is_kept_without_corrections():
    """Law none, no beam: sum of output * covered length = integral of input over the footprint."""
    cfg = CanonicalConfig(slant_resolution=0.05, ground_resolution=0.13, lambertian_law="none",
                          beam_correction=False, max_ground_range=45.0)
    rng = np.random.default_rng(7)
    n, h = 800, 9.0
    row = rng.uniform(0, 500, 2 * n)
    out = canonicalize(row, h, cfg).astype(np.float64)
    r_edges = np.arange(n + 1) * 0.05
    g = np.sqrt(np.maximum(r_edges**2 - h * h, 0))
    g_min, g_max = h * math.tan(math.radians(30.0)), g[-1]
    foot = np.diff(np.clip(g, g_min, g_max))
    bins = np.arange(out.size // 2 + 1) * 0.13
    cover = np.clip(np.minimum(bins[1:], g_max) - np.maximum(bins[:-1], g_min), 0, None)
    m = out.size // 2
    for side_raw, side_out in ((row[:n][::-1], out[:m][::-1]), (row[n:], out[m:])):
        integral = float((side_raw * foot).sum())
        weighted = float(np.nansum(side_out * cover))
        assert abs(weighted - integral) / integral < 1e-6


def test_streaming_fixes_the_grid_on_the_first_ping():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    t = CanonicalTransform(cfg)
    assert t.grid is None
    first = t(np.ones(2 * 1000), 5.0)
    assert t.grid.n_bins == 600 and first.shape == (1200,)
    later = t(np.ones(2 * 500), 5.0)  # a shorter ping still lands on the same grid
    assert later.shape == (1200,)
    assert np.isnan(later[:600][:-int(15 / 0.05) - 1]).all()
    np.testing.assert_array_equal(t.grid.display_offsets[599:601], [-0.025, 0.025])


def test_stages_are_the_intermediate_corrections():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    t = CanonicalTransform(cfg)
    row = np.random.default_rng(3).uniform(1, 100, 2048)
    st_ = t.stages(row, 5.0)
    assert st_.beam_corrected.shape == st_.angle_corrected.shape == (1, 2048)
    np.testing.assert_array_equal(st_.canonical[0], canonicalize(row, 5.0, cfg))
    r = (np.arange(1024) + 0.5) * 0.03
    starboard_angle = st_.angle_corrected[0, 1024:]
    assert np.isnan(starboard_angle[r <= 5.0]).all() and np.isfinite(starboard_angle[r > 5.0]).all()
    ratio = starboard_angle[r > 5.0] / st_.beam_corrected[0, 1024:][r > 5.0]
    np.testing.assert_allclose(ratio, 1 / (5.0 / r[r > 5.0]) ** 2, rtol=1e-5)


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("slant_resolution", 0.0, "slant_resolution must be > 0, got 0.0"),
        ("ground_resolution", -0.1, "ground_resolution must be > 0, got -0.1"),
        ("ground_resolution", float("nan"), "ground_resolution must be a number"),
        ("first_sample_range", -1.0, "first_sample_range must be in [0, inf)"),
        ("max_ground_range", -5.0, "max_ground_range must be in [0, inf)"),
        ("max_ground_range", float("inf"), "max_ground_range must be in"),
        ("lambertian_law", "sin",
         "lambertian_law must be one of none, cos, cos2, cot, adaptive, got 'sin'"),
        ("beam_correction", "yes", "beam_correction must be true or false"),
        ("beam_width_deg", 0.0, "beam_width_deg must be in (0, 180), got 0.0"),
        ("beam_width_deg", 180.0, "beam_width_deg must be in (0, 180)"),
        ("depression_deg", 91.0, "depression_deg must be in [0, 90], got 91.0"),
        ("nadir_angle_deg", 90.0, "nadir_angle_deg must be in [0, 90), got 90.0"),
        ("nadir_angle_deg", 95.0, "nadir_angle_deg must be in [0, 90)"),
        ("slant_resolution", "0.1", "slant_resolution must be a number, got '0.1'"),
    ],
)
def test_config_refuses_bad_values(field, value, words):
    params = {"slant_resolution": 0.03, "ground_resolution": 0.05, field: value}
    with pytest.raises(ValueError) as e:
        CanonicalConfig(**params)
    assert words in str(e.value)


def test_config_refuses_a_grid_too_fine():
    with pytest.raises(ValueError, match="bins per side"):
        CanonicalConfig(slant_resolution=0.03, ground_resolution=1e-5, max_ground_range=1000.0)


def test_config_defaults_and_replace():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    assert (cfg.first_sample_range, cfg.max_ground_range, cfg.lambertian_law, cfg.beam_correction,
            cfg.beam_width_deg, cfg.depression_deg, cfg.nadir_angle_deg) == (
        0.0, 0.0, "adaptive", True, 60.0, 30.0, 30.0)  # adaptive: even on real data
    assert cfg.replace(lambertian_law="cot").lambertian_law == "cot"
    with pytest.raises(ValueError, match="lambertian_law"):
        cfg.replace(lambertian_law="tan")


@pytest.mark.parametrize(
    ("raw", "altitude", "words"),
    [
        (np.ones(11), 5.0, "width must be even"),
        (np.ones(0), 5.0, "at least one ping"),
        (np.ones((0, 10)), 5.0, "at least one ping"),
        (np.ones((2, 2, 10)), 5.0, "one display row (2n,) or a chunk (N, 2n)"),
        (np.ones((3, 10)), np.ones(2), "one value per ping (3,)"),
        (np.ones(10, dtype=complex), 5.0, "got dtype complex128"),
        (np.ones(10, dtype=bool), 5.0, "got dtype bool"),
        (np.ones(10), "high", "altitude must be a number"),
    ],
)
def test_canonicalize_refuses_bad_shapes(raw, altitude, words):
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    with pytest.raises(ValueError) as e:
        canonicalize(raw, altitude, cfg)
    assert words in str(e.value)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 0.0, -3.0])
def test_bad_altitude_gives_nan_row_not_an_exception(bad):
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    out = canonicalize(np.ones((2, 200)), np.array([bad, 1.0]), cfg)
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).any()


@settings(max_examples=40, deadline=None)
@given(params=configs, n=st.integers(2, 150), seed=st.integers(0, 2**31))
def test_counted_and_fast_paths_agree(params, n, seed):
    """The masked path (per-sample counts, cover summed from the pieces) and the fast path
    (every sample counts, cover from the bin edges) give the same means."""
    cfg = CanonicalConfig(**params)
    rng = np.random.default_rng(seed)
    rows = rng.uniform(0, 1000, (3, 2 * n))
    alts = rng.uniform(0.5, 30.0, 3)
    transform = CanonicalTransform(cfg)
    fast = transform(rows, alts)
    counted = transform.stages(rows, alts).canonical  # stages always build the masks
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(counted))
    ok = ~np.isnan(fast)
    np.testing.assert_allclose(fast[ok], counted[ok], rtol=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(1, 60),
    m=st.integers(1, 40),
    resolution=st.sampled_from([0.05, 0.1, 0.3, 1.0, 1 / 3]),
    seed=st.integers(0, 2**31),
    snap=st.floats(0.0, 1.0),
)
def test_pieces_tile_the_footprints(n, m, resolution, seed, snap):
    """Every footprint's pieces add up to its length and every bin's pieces to its cover,
    also when footprint edges fall exactly on bin edges or a footprint spans many bins."""
    from sss_canonical_ros.core.resample import Pieces

    rng = np.random.default_rng(seed)
    bin_edges = resolution * np.arange(m + 1, dtype=np.float64)
    top = float(bin_edges[-1])
    foot = np.sort(rng.uniform(0.0, top, (2, n + 1)), axis=1)
    on_edge = rng.random(foot.shape) < snap  # snap some edges onto bin edges: ties
    foot[on_edge] = bin_edges[rng.integers(0, m + 1, on_edge.sum())]
    foot.sort(axis=1)
    pieces = Pieces.cut(foot, bin_edges)
    for p in range(2):
        # Per footprint: its tail plus every head piece that belongs to it.
        owned = pieces.tail[p].copy()
        held = pieces.head[p] > 0
        np.add.at(owned, pieces.holder[p][held], pieces.head[p][held])
        np.testing.assert_allclose(owned, np.diff(foot[p]), atol=1e-12)
        # Per bin: the tails of its run plus its head are its length inside the span.
        runs = pieces.run_start[p]
        tails = np.array([pieces.tail[p][runs[i]:runs[i + 1]].sum() for i in range(m)])
        np.testing.assert_array_equal(pieces.no_tails[p], runs[1:] == runs[:-1])
        np.testing.assert_allclose(tails + pieces.head[p], pieces.cover[p], atol=1e-12)
