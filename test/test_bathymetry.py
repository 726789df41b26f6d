"""The GeoTIFF DEM reader (io/bathymetry.py): heights in the poses' frame whatever the DEM's
CRS, bad files refused in one line or their bad cells counted, and bounded memory on a
20,000 x 20,000 grid."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import rasterio
from pyproj import Transformer
from rasterio.transform import Affine, from_origin
from rasterio.windows import Window

from sss_canonical_ros.core import CanonicalConfig, canonicalize
from sss_canonical_ros.core.elevation import GridElevation
from sss_canonical_ros.core.terrain_transform import TerrainTransform
from sss_canonical_ros.errors import BathymetryError
from sss_canonical_ros.io.bathymetry import Bathymetry, write_dem_geotiff

E0, N0 = 500_000.0, 6_500_000.0  # a corner in UTM 33N


def _plane(x, y):
    return -40.0 + 0.05 * (x - E0) - 0.03 * (y - N0)


def _write(path: Path, grid: np.ndarray, transform: Affine, crs: str | None, **extra) -> Path:
    profile = dict(driver="GTiff", dtype=str(grid.dtype), count=1, width=grid.shape[1],
                   height=grid.shape[0], crs=crs, transform=transform, tiled=True,
                   blockxsize=64, blockysize=64, compress="deflate")
    profile.update(extra)
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(grid[np.newaxis])
    return path


def _plane_dem(tmp_path: Path, crs: str = "EPSG:32633", name: str = "dem.tif") -> Path:
    dem = GridElevation.from_function(_plane, (E0, N0, E0 + 400, N0 + 300), 1.0)
    return write_dem_geotiff(tmp_path / name, dem, crs)


def _points(rng: np.random.Generator, k: int = 500) -> tuple[np.ndarray, np.ndarray]:
    return E0 + rng.uniform(1, 399, k), N0 + rng.uniform(1, 299, k)


def test_heights_in_the_dems_own_crs(tmp_path):
    x, y = _points(np.random.default_rng(0))
    with Bathymetry(_plane_dem(tmp_path), "EPSG:32633") as dem:
        assert dem.cell_size == pytest.approx(1.0) and dem.notes == []
        np.testing.assert_allclose(dem.heights(x, y), _plane(x, y), atol=1e-4)
        assert np.isnan(dem.heights(np.array([E0 - 5.0, E0 + 100]), np.array([N0 + 5, N0 - 9])
                                    )).all()  # off the grid


@pytest.mark.parametrize("poses_crs", ["EPSG:32632", "EPSG:25833", "EPSG:3857"])
def test_heights_from_another_crs(tmp_path, poses_crs):
    """The poses in a neighbouring UTM zone, ETRS89 / UTM 33N, Web Mercator: the points go to
    the DEM's CRS (locally affine, checked), the heights are the plane's."""
    x, y = _points(np.random.default_rng(1))
    to_poses = Transformer.from_crs("EPSG:32633", poses_crs, always_xy=True)
    px, py = (np.asarray(v) for v in to_poses.transform(x, y))
    with Bathymetry(_plane_dem(tmp_path), poses_crs) as dem:
        np.testing.assert_allclose(dem.heights(px, py), _plane(x, y), atol=2e-3)
        assert 0.5 < dem.cell_size < 2.5  # a metre cell, as seen in the poses' frame


def test_a_geographic_dem_under_utm_poses(tmp_path):
    """A DEM in longitude/latitude (EPSG:4326), poses in UTM 33N."""
    to_geo = Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True)
    lon0, lat0 = to_geo.transform(E0 - 50, N0 + 350)
    step = 1e-5  # ~0.6 m of longitude, 1.1 m of latitude at 58 N
    cols, rows = 900, 400
    lon = lon0 + step * (np.arange(cols) + 0.5)
    lat = lat0 - step * (np.arange(rows) + 0.5)
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True)
    ge, gn = to_utm.transform(*np.meshgrid(lon, lat))
    path = _write(tmp_path / "geo.tif", _plane(np.asarray(ge), np.asarray(gn)),
                  from_origin(lon0, lat0, step, step), "EPSG:4326")
    x, y = E0 + np.linspace(20, 200, 50), N0 + np.linspace(20, 280, 50)
    with Bathymetry(path, "EPSG:32633") as dem:
        np.testing.assert_allclose(dem.heights(x, y), _plane(x, y), atol=5e-3)
        assert 0.5 < dem.cell_size < 0.7


def test_a_dem_without_crs_is_in_the_poses_own_metres(tmp_path):
    path = _plane_dem(tmp_path, crs="")
    x, y = _points(np.random.default_rng(2))
    with Bathymetry(path, "map") as dem:
        assert dem.notes == [f"{path}: no CRS; taken in the poses' own metres"]
        np.testing.assert_allclose(dem.heights(x, y), _plane(x, y), atol=1e-4)


def test_a_rotated_grid(tmp_path):
    """A geotransform with rotation (a grid laid along a survey line, 30 deg)."""
    angle = math.radians(30.0)
    cell = 0.5
    t = Affine(cell * math.cos(angle), -cell * math.sin(angle), E0,
               -cell * math.sin(angle), -cell * math.cos(angle), N0 + 300)
    rows, cols = 400, 500
    cc, rr = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    gx, gy = t @ (cc, rr)
    path = _write(tmp_path / "rot.tif", _plane(gx, gy), t, "EPSG:32633")
    probe_c, probe_r = np.random.default_rng(3).uniform(2, 390, (2, 200))
    x, y = t @ (probe_c, probe_r)
    with Bathymetry(path, "EPSG:32633") as dem:
        assert dem.cell_size == pytest.approx(cell)
        np.testing.assert_allclose(dem.heights(np.asarray(x), np.asarray(y)),
                                   _plane(np.asarray(x), np.asarray(y)), atol=1e-6)


def test_feet_are_metres_and_other_units_are_refused(tmp_path):
    grid = np.full((50, 50), -100.0)  # -100 ft
    path = _write(tmp_path / "ft.tif", grid, from_origin(0, 50, 1, 1), None)
    with rasterio.open(path, "r+") as dst:
        dst.set_band_unit(1, "ft")
    with Bathymetry(path, "map") as dem:
        assert dem.heights(np.array([10.0]), np.array([10.0]))[0] == pytest.approx(-30.48)
    with rasterio.open(path, "r+") as dst:
        dst.set_band_unit(1, "fathom")
    with pytest.raises(BathymetryError, match="elevations in 'fathom'; give them in metres"):
        Bathymetry(path, "map")


def test_holes_nodata_and_absurd_values(tmp_path):
    grid = np.full((64, 64), -30.0, dtype=np.float32)
    grid[10, 10] = -9999.0  # nodata
    grid[20, 20] = np.nan  # a hole
    grid[30, 30] = -99999.0  # absurd: no sea is that deep
    grid[40, 40] = 3.0e38  # absurd
    path = _write(tmp_path / "holes.tif", grid, from_origin(0, 64, 1, 1), None, nodata=-9999.0)
    with Bathymetry(path, "map") as dem:
        z = dem.heights(np.array([10.5, 20.5, 30.5, 40.5, 50.5]),
                        np.array([53.5, 43.5, 33.5, 23.5, 13.5]))
        assert np.isnan(z[:4]).all() and z[4] == pytest.approx(-30.0)
        assert dem.counts.absurd_cells == 2
        assert any("beyond +-12000 m taken as holes" in n for n in dem.notes)


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8, 0.97])
def test_a_truncated_geotiff_is_refused_or_its_lost_blocks_are_holes(tmp_path, fraction):
    dem = GridElevation(np.full((512, 512), -25.0), 0.0, 512.0, 1.0)
    whole = write_dem_geotiff(tmp_path / "whole.tif", dem, "")
    data = whole.read_bytes()
    cut = tmp_path / "cut.tif"
    cut.write_bytes(data[:int(len(data) * fraction)])
    x, y = np.meshgrid(np.arange(0.5, 512, 8.0), np.arange(0.5, 512, 8.0))
    try:
        reader = Bathymetry(cut, "map")
    except BathymetryError as e:  # the header or the georeferencing is gone
        assert str(e).startswith(f"{cut}: ") and "\n" not in str(e)
        return
    with reader:
        z = reader.heights(x.ravel(), y.ravel())
    good = np.isfinite(z)
    assert np.all(z[good] == -25.0)  # what it reads is right, the rest is holes
    if not good.all():
        assert reader.counts.unreadable_blocks > 0
        assert any("cannot be read" in n for n in reader.notes)


def test_files_it_cannot_use_are_refused_in_one_line(tmp_path):
    text = tmp_path / "notes.tif"
    text.write_text("not a tiff\n")
    plain = _write(tmp_path / "plain.tif", np.zeros((8, 8)), Affine.identity(), None)
    for path, words in ((text, "not a readable GeoTIFF"), (plain, "no georeferencing"),
                        (tmp_path / "missing.tif", "no such file")):
        with pytest.raises(BathymetryError, match=words) as e:
            Bathymetry(path, "map")
        assert "\n" not in str(e.value)
    with pytest.raises(BathymetryError, match="is in EPSG:32633 but the poses are in 'map'"):
        Bathymetry(_plane_dem(tmp_path), "map")


def test_the_window_and_the_block_cache_give_the_grids_own_heights(tmp_path):
    """Along a track, through a small cache (evictions) and queries too wide for one window
    (gathered by blocks): the heights equal the in-memory grid's bilinear ones."""
    rng = np.random.default_rng(4)
    grid = np.round(rng.normal(-30, 2, (600, 700)) * 64) / 64  # exact in float32
    memory = GridElevation(grid, E0, N0 + 600, 1.0)
    path = write_dem_geotiff(tmp_path / "track.tif", memory, "EPSG:32633", tile=64)
    with Bathymetry(path, "EPSG:32633", max_memory_mb=0.5) as dem:
        for k in range(40):  # a track across the grid, 60 m of swath per ping
            x = E0 + 30 + 16 * k + np.linspace(-30, 30, 121)
            y = N0 + 40 + 13 * k + 0.5 * np.linspace(-30, 30, 121)
            np.testing.assert_array_equal(dem.heights(x, y), memory.heights(x, y))
        assert dem.counts.evictions > 0 and dem.counts.windows > 1
        wide_x, wide_y = E0 + rng.uniform(0, 700, 2000), N0 + rng.uniform(0, 600, 2000)
        np.testing.assert_allclose(dem.heights(wide_x, wide_y), memory.heights(wide_x, wide_y),
                                   rtol=1e-12)


def test_the_transform_over_a_flat_geotiff_is_the_flat_transform(tmp_path):
    dem = GridElevation(np.full((300, 300), -35.0), E0, N0 + 300, 1.0)
    path = write_dem_geotiff(tmp_path / "flat.tif", dem, "EPSG:32633")
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    row = np.random.default_rng(5).integers(0, 9000, 4000).astype(np.uint16)
    with Bathymetry(path, "EPSG:32633") as reader:
        t = TerrainTransform(cfg, reader)
        for k in range(5):
            ping = t.ping(row, 7.5, x=E0 + 100 + k, y=N0 + 150, heading_deg=77.0)
            np.testing.assert_array_equal(ping.row, canonicalize(row, 7.5, cfg))


def test_a_dem_far_from_the_track_gives_counted_flat_pings(tmp_path):
    """A DEM of the wrong survey (10 km off): every ping flat, counted outside_dem."""
    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05, lambertian_law="cos2")
    row = np.random.default_rng(6).integers(0, 9000, 2000).astype(np.uint16)
    with Bathymetry(_plane_dem(tmp_path), "EPSG:32633") as reader:
        t = TerrainTransform(cfg, reader)
        for k in range(4):
            ping = t.ping(row, 6.0, x=E0 + 10_000.0 + k, y=N0, heading_deg=10.0)
            np.testing.assert_array_equal(ping.row, canonicalize(row, 6.0, cfg))
    assert t.counts.as_dict()["flat_outside_dem"] == 4 and t.counts.on_terrain == 0


_RSS_PROBE = textwrap.dedent("""
    import json, resource, sys
    import numpy as np
    from sss_canonical_ros.core import CanonicalConfig
    from sss_canonical_ros.core.terrain_transform import TerrainTransform
    from sss_canonical_ros.io.bathymetry import Bathymetry

    def rss_mib():
        return int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20

    cfg = CanonicalConfig(slant_resolution=60 / 2048, ground_resolution=0.05,
                          lambertian_law="cos2")
    row = np.random.default_rng(0).integers(0, 9000, 4096).astype(np.uint16)
    with Bathymetry(sys.argv[1], "EPSG:32633", max_memory_mb=48) as dem:
        t = TerrainTransform(cfg, dem)
        t.ping(row, 10.0, x=500_100.0, y=6_519_900.0, heading_deg=135.0)
        start = rss_mib()
        peak = start
        for k in range(1500):  # 18 km down the diagonal, a ping every 12 m
            s = 100.0 + 8.5 * k
            t.ping(row, 10.0, x=500_000.0 + s, y=6_520_000.0 - s, heading_deg=135.0)
            peak = max(peak, rss_mib())
        counts = dem.counts.as_dict()
    print(json.dumps({"start": start, "peak": peak, "counts": counts,
                      "terrain": t.counts.as_dict()}))
""")


@pytest.mark.slow
def test_a_20000_square_grid_is_read_in_bounded_memory(tmp_path):
    """A 20,000 x 20,000 grid (1.6 GB as float32), tiled, compressed and sparse on disk (tiles
    along its diagonal written, the rest absent: holes), walked along the diagonal through the
    terrain transform: the process grows by the block cache, not by the grid."""
    n, tile = 20_000, 512
    profile = dict(driver="GTiff", dtype="float32", count=1, width=n, height=n,
                   crs="EPSG:32633", transform=from_origin(500_000, 6_520_000, 1.0, 1.0),
                   tiled=True, blockxsize=tile, blockysize=tile, compress="deflate",
                   predictor=3, nodata=np.nan, SPARSE_OK=True, BIGTIFF="YES")
    path = tmp_path / "big.tif"
    ramp = (-40.0 + 0.01 * np.arange(tile, dtype=np.float32))[np.newaxis].repeat(tile, 0)
    with rasterio.open(path, "w", **profile) as dst:
        for i in range(n // tile):
            for j in range(max(0, i - 1), min(n // tile, i + 2)):
                dst.write(ramp[np.newaxis], window=Window(j * tile, i * tile, tile, tile))
    assert path.stat().st_size < 50 * 2**20
    done = subprocess.run([sys.executable, "-c", _RSS_PROBE, str(path)], capture_output=True,
                          text=True, timeout=600, check=True)
    report = json.loads(done.stdout)
    assert report["terrain"]["on_terrain"] == 1501
    assert report["counts"]["blocks_read"] > 60  # it did walk the grid's diagonal
    assert report["counts"]["evictions"] > 0
    # 48 MiB of cache, GDAL's 16 MiB, the window: far from the grid's 1526 MiB.
    print(report)
    assert report["peak"] - report["start"] < 120, report
