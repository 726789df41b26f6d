"""The terrain-aware transform (core/terrain.py, core/terrain_transform.py): equal to the flat
transform over a flat DEM, equal to a brute-force reading of its text over rough terrain,
exact over planes, and every fallback and every NaN counted."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st
from reference import assert_matches, transform_configs
from terrain_reference import terrain_reference

from sss_canonical_ros.core import CanonicalConfig, CanonicalTransform, canonicalize
from sss_canonical_ros.core.elevation import GridElevation
from sss_canonical_ros.core.enums import TerrainFallback, VerticalReference
from sss_canonical_ros.core.terrain import FLOOR, SHADOW, sample_profile, trace
from sss_canonical_ros.core.terrain_transform import TerrainTransform


def _flat_dem(x: float, y: float, reach: float, elevation: float, cell: float
              ) -> GridElevation:
    half = reach + 10 * cell
    size = math.ceil(2 * half / cell) + 1
    return GridElevation(np.full((size, size), elevation), west=x - half, north=y + half,
                         cell=cell)


def _terrain_dem(function, x: float = 0.0, y: float = 0.0, half: float = 80.0,
                 cell: float = 0.5) -> GridElevation:
    return GridElevation.from_function(function, (x - half, y - half, x + half, y + half), cell)


def _smooth_row(n: int, seed: int) -> np.ndarray:
    """A display row whose neighbouring samples differ little (the brute force's ground
    points land a sample early or late at bin edges, which must not matter)."""
    j = np.arange(n)
    rng = np.random.default_rng(seed)
    sides = [600 + 150 * np.sin(j / rng.uniform(15, 40) + rng.uniform(0, 6)) for _ in (0, 1)]
    return np.concatenate([sides[0][::-1], sides[1]])


# -- the flat DEM is the flat transform ----------------------------------------------------


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    params=transform_configs(0.0),
    n=st.integers(1, 200),
    altitude=st.floats(0.3, 40.0),
    roll=st.one_of(st.just(0.0), st.floats(-10.0, 10.0)),
    heading=st.floats(0.0, 360.0),
    x=st.floats(-1e4, 1e4),
    y=st.floats(-1e4, 1e4),
    elevation=st.floats(-3000.0, 50.0),
    cell=st.floats(0.2, 5.0),
    nan_fraction=st.sampled_from([0.0, 0.2]),
    seed=st.integers(0, 2**31),
)
def test_a_flat_dem_gives_the_flat_transform(params, n, altitude, roll, heading, x, y,
                                             elevation, cell, nan_fraction, seed):
    cfg = CanonicalConfig(**params)
    r_max = cfg.first_sample_range + n * cfg.slant_resolution
    reach = max(r_max, cfg.max_ground_range)
    assume(reach / cell < 2000)  # a DEM of a sane size for a test
    dem = _flat_dem(x, y, reach, elevation, cell)
    rng = np.random.default_rng(seed)
    row = rng.uniform(0.0, 1000.0, 2 * n)
    row[rng.random(2 * n) < nan_fraction] = np.nan
    ping = TerrainTransform(cfg, dem).ping(row, altitude, x=x, y=y, heading_deg=heading,
                                           roll_deg=roll)
    assert ping.fallback is None and ping.shadow == 0 and ping.beyond_dem == 0
    assert_matches(ping.row.astype(np.float64),
                   canonicalize(row, altitude, cfg, roll).astype(np.float64))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(50, 400), seed=st.integers(0, 2**31), window=st.integers(1, 6),
       heading=st.floats(0.0, 360.0))
def test_the_adaptive_law_over_a_flat_dem_is_the_flat_one(n, seed, window, heading):
    cfg = CanonicalConfig(slant_resolution=30.0 / n, ground_resolution=0.07,
                          lambertian_law="adaptive", adaptive_window=window)
    rng = np.random.default_rng(seed)
    dem = _flat_dem(0.0, 0.0, 40.0, -25.0, 1.0)
    terrain, flat = TerrainTransform(cfg, dem), CanonicalTransform(cfg)
    for _ in range(8):  # a stream: the learnt response carries from ping to ping
        row = rng.integers(0, 60000, 2 * n).astype(np.uint16)
        h, roll = rng.uniform(2.0, 12.0), rng.uniform(-5.0, 5.0)
        got = terrain.ping(row, h, x=rng.uniform(-5, 5), y=0.0, heading_deg=heading,
                           roll_deg=roll).row
        assert_matches(got.astype(np.float64), flat(row, h, roll=roll).astype(np.float64))


def test_off_the_dem_the_flat_model_serves_and_is_counted():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    dem = _flat_dem(0.0, 0.0, 40.0, -30.0, 1.0)
    t = TerrainTransform(cfg, dem)
    row = np.random.default_rng(3).integers(0, 4000, 2000).astype(np.uint16)
    far = t.ping(row, 7.0, x=5000.0, y=0.0, heading_deg=10.0)
    assert far.fallback is TerrainFallback.OUTSIDE_DEM and math.isnan(far.dem_nadir)
    np.testing.assert_array_equal(far.row, canonicalize(row, 7.0, cfg))
    t.ping(row, 7.0, x=math.nan, y=0.0, heading_deg=10.0)
    t.ping(row, 7.0, x=0.0, y=0.0, heading_deg=10.0)
    assert t.counts.as_dict() == {
        "pings": 3, "on_terrain": 1, "flat_no_dem": 0, "flat_no_pose": 1,
        "flat_outside_dem": 1, "flat_no_height": 0, "flat_below_seafloor": 0,
        "shadow_samples": 0, "layover_samples": 0, "beyond_dem_samples": 0}
    none = TerrainTransform(cfg, None).ping(row, 7.0, x=0.0, y=0.0, heading_deg=0.0)
    assert none.fallback is TerrainFallback.NO_DEM
    np.testing.assert_array_equal(none.row, canonicalize(row, 7.0, cfg))


def test_the_vertical_reference_pose_takes_the_height_from_z():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos")
    slope = math.tan(math.radians(8.0))
    dem = _terrain_dem(lambda x, y: -40.0 + slope * x + 0.3 * np.sin(y / 3.0))
    row = np.random.default_rng(4).integers(0, 4000, 2000).astype(np.uint16)
    by_altitude = TerrainTransform(cfg, dem).ping(row, 6.0, x=1.0, y=2.0, heading_deg=20.0)
    pose = TerrainTransform(cfg, dem, vertical_reference=VerticalReference.POSE)
    z = by_altitude.dem_nadir + 6.0
    by_z = pose.ping(row, math.nan, x=1.0, y=2.0, heading_deg=20.0, z=z)
    assert by_z.fallback is None and by_z.altitude == pytest.approx(6.0)
    np.testing.assert_allclose(by_z.row, by_altitude.row, rtol=1e-6)
    # The sonar below the DEM (say, a depth-positive DEM): flat at the altitude, counted.
    below = pose.ping(row, 6.0, x=1.0, y=2.0, heading_deg=20.0, z=by_altitude.dem_nadir - 1)
    assert below.fallback is TerrainFallback.BELOW_SEAFLOOR
    np.testing.assert_array_equal(below.row, canonicalize(row, 6.0, cfg))
    no_z = pose.ping(row, math.nan, x=1.0, y=2.0, heading_deg=20.0)
    assert no_z.fallback is TerrainFallback.NO_HEIGHT and np.isnan(no_z.row).all()


# -- exact over planes, and what the along-track slope does -----------------------------------


@settings(max_examples=40, deadline=None)
@given(across=st.floats(-15.0, 15.0), along=st.floats(-15.0, 15.0),
       heading=st.floats(0.0, 360.0), altitude=st.floats(3.0, 20.0))
def test_over_a_plane_every_sample_lands_where_the_geometry_says(across, along, heading,
                                                                 altitude):
    psi = math.radians(heading)
    starboard = np.array([math.cos(psi), -math.sin(psi)])
    forward = np.array([math.sin(psi), math.cos(psi)])
    gradient = (math.tan(math.radians(across)) * starboard
                + math.tan(math.radians(along)) * forward)  # dz/d(east), dz/d(north)
    dem = _terrain_dem(lambda x, y: -50.0 + gradient[0] * x + gradient[1] * y, cell=1.0)
    cfg = CanonicalConfig(slant_resolution=0.075, ground_resolution=0.1, lambertian_law="cos",
                          max_ground_range=70.0)
    geo = TerrainTransform(cfg, dem).geometry(800, altitude, x=0.0, y=0.0, heading_deg=heading)
    r = (np.arange(800) + 0.5) * 0.075
    normal = np.array([-gradient[0], -gradient[1], 1.0]) / math.hypot(1.0, *gradient)
    for side, outward in ((0, -starboard), (1, starboard)):
        p = float(gradient @ outward)  # the plane's slope away from the track
        a = 1.0 + p * p
        g = (altitude * p + np.sqrt(np.maximum(a * r * r - altitude**2, 0.0))) / a
        d = altitude - p * g
        lit = np.isfinite(geo.ground[side])
        assert lit.sum() > 300
        np.testing.assert_allclose(geo.ground[side, lit], g[lit], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(geo.depth[side, lit], d[lit], rtol=1e-9, atol=1e-9)
        depression = np.degrees(np.arcsin(np.clip(d / r, -1, 1)))
        np.testing.assert_allclose(geo.depression_deg[side, lit], depression[lit], atol=1e-6)
        ray = np.stack([g * outward[0], g * outward[1], -d]) / r
        incidence = np.degrees(np.arccos(np.clip(-(normal @ ray), -1, 1)))
        np.testing.assert_allclose(geo.incidence_deg[side, lit], incidence[lit], atol=1e-6)
        # The cut: the ray nadir_angle_deg from the vertical.
        cut = geo.nadir_cut[side]
        assert cut == pytest.approx(math.tan(math.radians(30.0)) * (altitude - p * cut))


def test_an_along_track_slope_only_tilts_the_normal():
    """Along track the floor rises 12 deg: the beam plane still meets a flat line, so every
    sample lands where the flat transform puts it; the normal tilts, cos i = cos(theta)
    cos(12 deg), so the cos2 law divides by cos^2(12 deg) more."""
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    alpha = math.radians(12.0)
    dem = _terrain_dem(lambda x, y: -30.0 + math.tan(alpha) * y, cell=1.0)  # heading north
    row = np.random.default_rng(5).integers(0, 4000, 2000).astype(np.uint16)
    got = TerrainTransform(cfg, dem).ping(row, 8.0, x=0.0, y=0.0, heading_deg=0.0)
    want = canonicalize(row, 8.0, cfg) / math.cos(alpha) ** 2
    assert_matches(got.row.astype(np.float64), want.astype(np.float64))


# -- rough terrain against the brute force ----------------------------------------------------


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.target))
@given(
    across=st.floats(-15.0, 15.0), along=st.floats(-15.0, 15.0),
    amplitude=st.floats(0.0, 0.8), wavelength=st.floats(8.0, 30.0),
    mound=st.floats(0.0, 2.5), mound_at=st.floats(-25.0, 25.0),
    heading=st.floats(0.0, 360.0), altitude=st.floats(4.0, 14.0),
    law=st.sampled_from(["none", "cos", "cos2", "cot"]), roll=st.floats(-6.0, 6.0),
    seed=st.integers(0, 2**31),
)
def test_rough_terrain_matches_the_brute_force(across, along, amplitude, wavelength, mound,
                                               mound_at, heading, altitude, law, roll, seed):
    psi = math.radians(heading)
    sx, sy = math.cos(psi), -math.sin(psi)
    fx, fy = math.sin(psi), math.cos(psi)
    ta, tb = math.tan(math.radians(across)), math.tan(math.radians(along))

    def elevation(x, y):
        o, a = x * sx + y * sy, x * fx + y * fy  # across (starboard +), along the track
        return (-40.0 + ta * o + tb * a + amplitude * np.sin(2 * np.pi * o / wavelength)
                + mound * np.exp(-((o - mound_at) ** 2 + a**2) / 2.0))

    # A fine DEM: the test is of the tracing; on a coarse one the two readings' normals (both
    # linear between nodes, of different quantities) part at grazing incidence.
    dem = _terrain_dem(elevation, half=45.0, cell=0.1)
    n = 500
    cfg = CanonicalConfig(slant_resolution=0.08, ground_resolution=0.1, lambertian_law=law,
                          max_ground_range=36.0)
    t = TerrainTransform(cfg, dem)
    row = _smooth_row(n, seed)
    ping = t.ping(row, altitude, x=0.0, y=0.0, heading_deg=heading, roll_deg=roll)
    assert ping.fallback is None
    profile, _ = sample_profile(dem, 0.0, 0.0, heading, t.profile_spacing,
                                math.ceil(44.0 / t.profile_spacing) + 1,
                                altitude=altitude)
    assert profile is not None
    want, cover, growth, least, most = terrain_reference(
        row, profile, roll, dr=0.08, r0=0.0, dg=0.1, m=360, law=law, beam_correction=True,
        beam_width_deg=60.0, depression_deg=30.0, nadir_angle_deg=30.0, g_max=36.0)
    got = ping.row.astype(np.float64)
    # Bins whole in the brute force, and whose neighbours are too (a footprint ends within a
    # bin of where the brute force's point-wise count ends it), where the range grows over
    # the ground (not on a face square to the ray, whose ground falls in one or two long
    # footprints, either of which is right to within a sample).
    whole = (cover == 1.0) & (growth > 0.2)
    # (Two bins each way: a narrow shadow at a sample's edge is held whole by that sample, or
    # by the next, as a hair of range decides.)
    whole[2:-2] &= whole[:-4] & whole[1:-3] & whole[3:-1] & whole[4:]
    whole[[0, 1, -2, -1]] = False
    # Not the two bins past the nadir cut: the sample straddling it has its centre in the
    # nadir zone, corrected on the first segment extended back here, at the cut there.
    cut = t.geometry(n, altitude, x=0.0, y=0.0, heading_deg=heading).nadir_cut
    ground = np.abs(t.grid.display_offsets)
    whole &= ground > np.where(t.grid.display_offsets < 0, cut[0], cut[1]) + 0.25
    assert whole.sum() > 200
    assert np.isfinite(got[whole]).all()
    # Away from grazing and (for cot) normal incidence: there a law divides by cos(i) or
    # sin(i) ~ 0, and the two readings' normals (each linear between nodes, in different
    # quantities) part by O(spacing^2) / cos(i) or / sin(i)^2.
    tame = whole & (most < 80.0) & ((least > 10.0) | (law != "cot"))
    # And where the value changes slowly: the brute force places ground to a point (1 mm),
    # which moves a bin whose value doubles across it by more than the tolerance.
    with np.errstate(invalid="ignore", divide="ignore"):
        change = np.maximum(np.abs(want[2:] / want[1:-1] - 1), np.abs(want[:-2] / want[1:-1] - 1))
    tame[1:-1] &= change < 0.1
    tame[[0, -1]] = False
    np.testing.assert_allclose(got[tame], want[tame], rtol=3e-3)
    # Elsewhere loosely, but not at the grazing limit (80 deg), which a sample's centre and
    # the brute force's point beside it may fall on either side of.
    loose = whole & (most < 79.0)
    np.testing.assert_allclose(got[loose], want[loose], rtol=3e-2)
    # Bins with no usable ground in the brute force, and none next to them: NaN here too.
    empty = (cover == 0.0) & (growth > 0.2)
    empty[1:-1] &= empty[:-2] & empty[2:]
    centre = np.arange(720) != 359
    centre[360] = False  # the two nadir bins sit next to each other across the track
    assert np.isnan(got[empty & centre]).all()


# -- shadows, layover, holes, edges ----------------------------------------------------------


def test_a_mound_casts_a_shadow_that_is_nan_and_counted():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    # Heading east: starboard is south (y < 0). A 2 m block 12 m to starboard, 3 m wide.
    block = lambda x, y: -30.0 + 2.0 * ((y < -12.0) & (y > -15.0))  # noqa: E731
    dem = _terrain_dem(block, cell=0.25)
    t = TerrainTransform(cfg, dem)
    row = np.full(4000, 800, dtype=np.uint16)
    ping = t.ping(row, 8.0, x=0.0, y=0.0, heading_deg=90.0)
    assert ping.shadow > 50 and t.counts.shadow_samples == ping.shadow
    m = ping.row.size // 2
    starboard = ping.row[m:]
    centres = (np.arange(m) + 0.5) * 0.05
    # The ray over the block's far top edge (15 m, 6 m below the sonar) meets the floor
    # (8 m below) at 15 * 8 / 6 = 20 m: the shadow, with the block's back face before it.
    assert np.isnan(starboard[(centres > 15.3) & (centres < 19.7)]).all()
    assert np.isfinite(starboard[(centres > 20.3) & (centres < 30)]).all()
    assert np.isfinite(starboard[(centres > 6) & (centres < 11.8)]).all()
    geo = t.geometry(2000, 8.0, x=0.0, y=0.0, heading_deg=90.0)
    assert (geo.kind[1] == SHADOW).sum() > 50
    assert np.isnan(geo.ground[1][geo.kind[1] == SHADOW]).all()
    port = ping.row[:m][::-1]
    assert np.isfinite(port[(centres > 5) & (centres < 50)]).all()


@pytest.mark.parametrize("law", ["cos2", "adaptive"])
def test_shadowed_pings_give_the_same_bins_by_mask_or_by_correction(monkeypatch, law):
    """A ping with a few samples in shadow is resampled over every footprint and its bins'
    cover corrected (cheaper); with many, over a mask: both give the same bins."""
    import sss_canonical_ros.core.terrain_transform as module

    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law=law)
    mounds = lambda x, y: -30.0 + 1.5 * np.exp(-((y + 12.0) ** 2) / 2) + 0.8 * np.sin(y / 2.3)  # noqa: E731
    dem = _terrain_dem(mounds, cell=0.25)
    rows = np.random.default_rng(8).integers(100, 4000, (6, 4000)).astype(np.uint16)
    got = {}
    for few in (0, 10**9):
        monkeypatch.setattr(module, "_FEW_LEFT_OUT", few)
        t = TerrainTransform(cfg, dem)
        got[few] = np.array([t.ping(r, 8.0 + 0.1 * i, x=0.0, y=0.0, heading_deg=90.0).row
                             for i, r in enumerate(rows)])
        assert t.counts.shadow_samples > 6 * 50
    np.testing.assert_array_equal(np.isnan(got[0]), np.isnan(got[10**9]))
    np.testing.assert_allclose(got[0], got[10**9], rtol=1e-6)


def test_a_wall_facing_the_sonar_is_layover_and_hides_the_ground_behind_it_in_range():
    cfg = CanonicalConfig(slant_resolution=0.02, ground_resolution=0.05, lambertian_law="none",
                          beam_correction=False)
    # Starboard (south): a 4 m cliff rising over 1 m at 14 m, steeper than any ray there.
    cliff = lambda x, y: -30.0 + 4.0 * np.clip((-y - 14.0), 0.0, 1.0)  # noqa: E731
    t = TerrainTransform(cfg, _terrain_dem(cliff, cell=0.1))
    ping = t.ping(np.full(3000, 500.0), 10.0, x=0.0, y=0.0, heading_deg=90.0)
    assert ping.layover > 0 and ping.shadow == 0
    m = ping.row.size // 2
    starboard = ping.row[m:]
    centres = (np.arange(m) + 0.5) * 0.05
    # Behind the cliff's foot its face and top come back in range only where the top's
    # slant range passes the foot's: sqrt(14^2 + 10^2) = 17.2 m = sqrt(g^2 + 6^2): g = 16.1.
    assert np.isnan(starboard[(centres > 14.2) & (centres < 15.9)]).all()
    assert np.isfinite(starboard[(centres > 16.3) & (centres < 28)]).all()
    np.testing.assert_allclose(starboard[(centres > 6) & (centres < 13.8)], 500.0)


def test_the_dem_ending_across_the_swath_gives_nan_beyond_it_counted():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    # Heading north: starboard is east. The DEM ends 20 m east of the track.
    dem = GridElevation(np.full((200, 120), -25.0), west=-100.0, north=100.0, cell=1.0)
    t = TerrainTransform(cfg, dem)
    row = np.random.default_rng(6).integers(1000, 3000, 4000).astype(np.uint16)
    ping = t.ping(row, 6.0, x=0.0, y=0.0, heading_deg=0.0)
    assert ping.fallback is None and ping.beyond_dem > 1000
    flat = canonicalize(row, 6.0, cfg)
    m = flat.size // 2
    np.testing.assert_array_equal(ping.row[:m], flat[:m])  # port, all on the DEM
    centres = (np.arange(m) + 0.5) * 0.05
    # The DEM knows the terrain up to its edge, half a cell past its last cell's centre.
    assert np.isnan(ping.row[m:][centres > 20.05]).all()
    np.testing.assert_array_equal(ping.row[m:][centres < 19.9], flat[m:][centres < 19.9])


def test_short_holes_are_bridged_and_long_ones_end_the_profile():
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    grid = np.full((200, 200), -25.0)
    grid[:, 110:112] = np.nan  # 2 cells, 10 m east of the track: bridged
    grid[:, 125:135] = np.nan  # 10 cells from 25 m: the profile ends there
    dem = GridElevation(grid, west=-100.0, north=100.0, cell=1.0)
    row = np.random.default_rng(7).integers(1000, 3000, 4000).astype(np.uint16)
    ping = TerrainTransform(cfg, dem).ping(row, 6.0, x=0.0, y=0.0, heading_deg=0.0)
    flat = canonicalize(row, 6.0, cfg)
    m = flat.size // 2
    centres = (np.arange(m) + 0.5) * 0.05
    starboard = ping.row[m:]
    np.testing.assert_allclose(starboard[centres < 23.0], flat[m:][centres < 23.0], rtol=1e-5)
    assert np.isnan(starboard[centres > 24.6]).all() and ping.beyond_dem > 0


def test_the_profile_samples_the_dem_where_the_beam_plane_is():
    """Depths and slopes of a sinusoidal floor with an along-track ramp, heading 30 deg."""
    psi = math.radians(30.0)
    sx, sy, fx, fy = math.cos(psi), -math.sin(psi), math.sin(psi), math.cos(psi)

    def elevation(x, y):
        o, a = x * sx + y * sy, x * fx + y * fy
        return -20.0 + 0.5 * np.sin(o / 4.0) + 0.1 * a

    dem = _terrain_dem(elevation, x=3.0, y=-2.0, cell=0.1)
    profile, z_nadir = sample_profile(dem, 3.0, -2.0, 30.0, 0.05, 401, altitude=5.0)
    assert profile is not None and profile.altitude == 5.0
    assert z_nadir == pytest.approx(elevation(3.0, -2.0) , abs=1e-3)
    g = 0.05 * np.arange(401)
    o0 = 3.0 * sx - 2.0 * sy
    for side, sign in ((0, -1.0), (1, 1.0)):
        z = -20.0 + 0.5 * np.sin((o0 + sign * g) / 4.0) + 0.1 * (3.0 * fx - 2.0 * fy)
        np.testing.assert_allclose(profile.depth[side], z_nadir + 5.0 - z, atol=2e-3)
        # Outward from the track: the port side's slope is -dz/d(offset).
        np.testing.assert_allclose(profile.across_slope[side],
                                   sign * 0.125 * np.cos((o0 + sign * g) / 4.0), atol=2e-3)
        np.testing.assert_allclose(profile.along_slope[side], 0.1, atol=1e-4)


def test_trace_keeps_the_first_return_and_finds_the_shadow_exactly():
    """A profile of four segments: floor, a rise, a drop behind it, floor. The shadow's end
    is where the ray over the rise's top meets the floor."""
    from sss_canonical_ros.core.terrain import BeamPlaneProfile

    g = np.arange(0.0, 40.5, 0.5)
    z = np.where(g < 10, 0.0, np.where(g < 12, (g - 10) * 1.0, np.where(g < 13, 2.0, 0.0)))
    depth = np.stack([8.0 - z, 8.0 - z])
    zeros = np.zeros_like(depth)
    traced = trace(BeamPlaneProfile(0.5, depth, zeros, zeros, 8.0), math.tan(math.radians(30)))
    # The top's last node (12.5 m, 6 m down) casts the shadow: the ray over it reaches the
    # floor (8 m down) at 12.5 * 8 / 6.
    shadow_end = 12.5 * 8 / 6
    near, far = math.hypot(12.5, 6.0), math.hypot(shadow_end, 8.0)
    assert traced.gap_near.tolist() == pytest.approx([near, near])
    assert traced.gap_far.tolist() == pytest.approx([far, far])
    where = traced.locate(np.array([15.0, 18.0, 20.0]), step=1.0)
    assert where.kind[1].tolist() == [SHADOW, SHADOW, FLOOR]
    # Inside the shadow's range span: its near end, but within a step of its far end, the far.
    assert where.ground[1, :2].tolist() == pytest.approx([12.5, shadow_end])
    assert where.ground[1, 2] == pytest.approx(math.sqrt(20.0**2 - 64.0))


@pytest.mark.parametrize("raw, words", [
    (np.ones((2, 8)), "one display row"),
    (np.ones(7), "one display row"),
    (np.array(["a", "b"]), "real integer or float"),
])
def test_bad_rows_are_refused(raw, words):
    cfg = CanonicalConfig(slant_resolution=0.1, ground_resolution=0.1)
    with pytest.raises(ValueError, match=words):
        TerrainTransform(cfg, None).ping(raw, 5.0, x=0.0, y=0.0, heading_deg=0.0)
