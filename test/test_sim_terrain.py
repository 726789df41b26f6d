"""The DEM-driven simulator (sim/terrain.py), and what the terrain-aware transform does with its
pings against the flat model: placed on the map at zero shift, even over a uniform floor."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from sss_canonical_ros.core import CanonicalTransform
from sss_canonical_ros.core.terrain_transform import TerrainTransform
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.evaluation.terrain import band_evenness, flat_misplacement, placement_shifts
from sss_canonical_ros.io.bags import open_bag
from sss_canonical_ros.io.bathymetry import Bathymetry
from sss_canonical_ros.sim.forward import NOISE_FLOOR, simulate_line
from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.seafloor import Seafloor
from sss_canonical_ros.sim.survey import canonical_config
from sss_canonical_ros.sim.terrain import (
    TerrainOptions,
    simulate_terrain_survey,
    write_terrain_survey,
)


def _options(**changes) -> SurveyOptions:
    base = dict(lines=1, pings=120, samples=1024, slant_range=50.0, altitudes=(10.0,),
                altitude_profile="constant", seed=7, law="cos2", heading_deg=90.0)
    base.update(changes)
    return SurveyOptions(**base)


def _transform(survey, model: str, max_ground_range: float = 42.0,
               law: str | None = None) -> tuple[np.ndarray, object]:
    """Every ping of line 0 through the flat or the terrain transform; rows and the grid."""
    line = survey.lines[0]
    cfg = canonical_config(survey.options, law).replace(max_ground_range=max_ground_range)
    if model == "flat":
        t = CanonicalTransform(cfg)
        return t(line.raw, line.altitudes), t.grid
    east, north, heading = survey.track(line)
    t = TerrainTransform(cfg, survey.dem)
    rows = np.array([t.ping(line.raw[i], line.altitudes[i], east[i], north[i], heading).row
                     for i in range(len(line.raw))])
    assert t.counts.on_terrain == len(line.raw)
    return rows, t.grid


def _shifts(survey, rows, grid):
    east, north, heading = survey.track(survey.lines[0])
    return placement_shifts(rows, grid.display_offsets, east, north,
                            np.full(len(east), heading), survey.reflectivity_at)


def test_over_a_flat_floor_it_renders_what_the_flat_simulator_does():
    """No speckle, a uniform floor: the terrain simulator's point-by-point echo and the flat
    one's exact footprint means agree sample by sample on the floor."""
    opts = _options(speckle_looks=0.0, pings=30)
    survey = simulate_terrain_survey(opts, TerrainOptions(reflectivity="uniform"))
    res = opts.map_resolution
    cols = survey.reflectivity.shape[1]
    floor = Seafloor(np.full((opts.pings, cols), 0.3, np.float32),
                     np.zeros((opts.pings, cols), np.float32), opts.ping_spacing, res,
                     survey.y_origin)
    flat = simulate_line(floor, floor.column_of(0.0), survey.lines[0].altitudes, opts,
                         np.random.default_rng(0)).astype(np.float64)
    mine = survey.lines[0].raw.astype(np.float64)
    n = opts.samples
    r = (np.arange(n) + 0.5) * opts.slant_resolution
    on_floor = r > 1.2 * 10.0  # past the first return's edge
    for side in (mine[:, :n][:, ::-1], mine[:, n:]):
        ratio = side.mean(axis=0)[on_floor] / flat[:, n:].mean(axis=0)[on_floor]
        # (The noise floor is drawn apart in each: where the echo nears it, far out, they
        # part by its spread over 30 pings.)
        assert np.median(np.abs(ratio - 1)) < 0.01 and np.quantile(np.abs(ratio - 1), 0.95) < 0.03


def test_a_mound_casts_a_shadow_of_noise_and_the_dem_is_the_terrain():
    opts = _options(pings=40, speckle_looks=0.0)
    terrain = TerrainOptions(mound_height=3.0, mound_sigma=1.5, mound_across=15.0,
                             mound_along=2.0, reflectivity="uniform")
    survey = simulate_terrain_survey(opts, terrain)
    row = survey.lines[0].raw[20].astype(np.float64)  # the ping over the mound's top
    n = opts.samples
    starboard = row[n:]
    r = (np.arange(n) + 0.5) * opts.slant_resolution
    # The ray over the top (15 m out, 7 m below the sonar) meets the floor at 15 * 10 / 7.
    behind = (r > math.hypot(16.5, 10.0)) & (r < math.hypot(15 * 10 / 7 - 0.5, 10.0))
    lit = (r > math.hypot(24.0, 10.0)) & (r < 40.0)
    noise = NOISE_FLOOR * opts.full_scale  # the noise floor's mean: all a shadow holds
    assert starboard[behind].mean() < 1.5 * noise < 0.05 * starboard[lit].mean()
    # The DEM is the terrain at its cells' centres.
    x, y = survey.to_survey(*np.meshgrid(np.linspace(5, 10, 4), np.linspace(-20, -5, 4)))
    np.testing.assert_allclose(survey.dem.heights(*np.meshgrid(np.linspace(5, 10, 4),
                                                               np.linspace(-20, -5, 4))),
                               survey.terrain.elevation(x, y), atol=0.02)


def test_the_survey_on_disk_has_its_dem_beside_the_bags(tmp_path):
    opts = _options(pings=12, samples=256, slant_range=30.0, altitudes=(8.0,))
    for crs, frame in (("", "map"), ("EPSG:32633", "EPSG:32633")):
        survey = simulate_terrain_survey(
            opts.replace(origin_east=500_000.0, origin_north=6_500_000.0),
            TerrainOptions(across_slope_deg=5.0, crs=crs))
        out = write_terrain_survey(survey, tmp_path / (crs or "local"))
        assert sorted(p.name for p in out.iterdir()) == [
            "bags", "dem.tif", "params.yaml", "reflectivity.npy", "terrain.yaml", "truth"]
        meta = yaml.safe_load((out / "terrain.yaml").read_text())
        assert meta["dem"]["crs"] == crs and meta["terrain"]["across_slope_deg"] == 5.0
        with Bathymetry(out / "dem.tif", frame) as dem:
            assert dem.crs == crs
            x, y = 500_005.0 + np.arange(5.0), 6_500_003.0 + np.zeros(5)
            np.testing.assert_allclose(dem.heights(x, y), survey.dem.heights(x, y), atol=1e-4)
        with open_bag(out / "bags" / "line_0") as bag:
            frames = {m.message.header.frame_id for m in bag.messages(["/odom"])}
        assert frames == {frame}


def test_bad_terrain_options_are_refused():
    for bad, words in ((dict(across_slope_deg=40.0), "across_slope_deg must be in"),
                       (dict(dem_resolution=0.0), "dem_resolution must be > 0"),
                       (dict(reflectivity="stripes"), "reflectivity must be one of")):
        with pytest.raises(SimulationError, match=words):
            TerrainOptions(**bad)
    with pytest.raises(SimulationError, match="coarsen dem_resolution"):
        simulate_terrain_survey(_options(pings=100000),
                                TerrainOptions(dem_resolution=0.01))


# -- measured: a sand-wave line and the steepest slopes -------------------------------------


@pytest.fixture(scope="module")
def sand_wave_line():
    """The sand-wave line: 6 deg across, 0.8 m sand waves (15 m, crests along the track),
    a textured floor and a uniform one over the same terrain."""
    terrain = TerrainOptions(across_slope_deg=6.0, wave_amplitude=0.8, wave_length=15.0)
    return {refl: simulate_terrain_survey(_options(), terrain.replace(reflectivity=refl))
            for refl in ("textured", "uniform")}


def test_on_the_sand_wave_line_every_band_is_placed_at_zero_shift(sand_wave_line):
    survey = sand_wave_line["textured"]
    rows, grid = _transform(survey, "terrain")
    bands = [b for b in _shifts(survey, rows, grid) if b.correlation > 0.3]
    assert len(bands) >= 10 and {b.side for b in bands} == {"port", "starboard"}
    assert max(abs(b.shift) for b in bands) <= 0.05  # within one bin
    # The flat model's rows meet the truth worse at zero shift in every band.
    flat_rows, _ = _transform(survey, "flat")
    for model_rows, want in ((rows, 0.35), (flat_rows, None)):
        zero = placement_shifts(model_rows, grid.display_offsets,
                                *survey.track(survey.lines[0])[:2],
                                np.full(len(rows), 90.0), survey.reflectivity_at,
                                max_shift=0.0)
        if want is not None:
            best = {(b.side, b.near): b.correlation for b in zero}
            assert min(best.values()) > want
        else:
            assert all(b.correlation < best[(b.side, b.near)] for b in zero
                       if (b.side, b.near) in best)
    # Where the flat model puts the samples: a metre off by 14 m (port, down the slope, too far
    # out: the floor is nearer; starboard, up it, too near).
    line = survey.lines[0]
    east, north, heading = survey.track(line)
    cfg = canonical_config(survey.options)
    geometry = TerrainTransform(cfg, survey.dem).geometry(
        survey.options.samples, float(line.altitudes[60]), east[60], north[60], heading)
    centres = (np.arange(survey.options.samples) + 0.5) * cfg.slant_resolution
    error = {(b.side, b.near): b.shift
             for b in flat_misplacement(geometry.ground, centres, float(line.altitudes[60]))}
    assert error[("port", 14.0)] < -0.6 and error[("starboard", 14.0)] > 0.4


def test_on_the_sand_wave_line_a_uniform_floor_comes_out_even(sand_wave_line):
    survey = sand_wave_line["uniform"]
    flat_rows, grid = _transform(survey, "flat")
    terrain_rows, _ = _transform(survey, "terrain")
    offsets = grid.display_offsets
    assert band_evenness(terrain_rows, offsets) <= 0.06
    assert band_evenness(flat_rows, offsets) > 0.3
    # The adaptive law, learnt against the terrain's incidence, evens it too; learnt against
    # the flat model's angles, it cannot (the same flat angle meets every phase of the waves).
    adaptive, _ = _transform(survey, "terrain", law="adaptive")
    flat_adaptive, _ = _transform(survey, "flat", law="adaptive")
    assert band_evenness(adaptive, offsets) <= 0.06 < band_evenness(flat_adaptive, offsets)


@pytest.mark.parametrize("across, along", [(15.0, 0.0), (-15.0, 0.0), (0.0, 15.0),
                                           (10.6, 10.6)])
def test_slopes_up_to_15_degrees_are_placed_at_zero_shift(across, along):
    terrain = TerrainOptions(across_slope_deg=across, along_slope_deg=along)
    survey = simulate_terrain_survey(_options(pings=80), terrain)
    rows, grid = _transform(survey, "terrain", max_ground_range=30.0)
    bands = [b for b in _shifts(survey, rows, grid) if b.correlation > 0.3]
    assert len(bands) >= 6
    assert max(abs(b.shift) for b in bands) <= 0.05
