"""A bathymetry grid (DEM) from a GeoTIFF, read by blocks in bounded memory (docs/terrain.md).

:class:`Bathymetry` is a :class:`~sss_canonical_ros.core.elevation.ElevationModel`: bilinear
elevations (m, up positive) at points of the poses' frame, for the terrain-aware transform.

- **Frames.** A DEM with a CRS is read in the poses' CRS directly when they agree, else the
  query points go to the DEM's CRS through pyproj (locally affine over a ping: three points are
  transformed exactly and the affine map is checked at the corners of the query, or every point
  is transformed). A DEM without a CRS is taken in the poses' own metres (a local ``map``
  frame), and says so in :attr:`Bathymetry.notes`. A DEM with a CRS and poses without one (a
  frame id such as ``map``) cannot be placed: refused in one line.
- **Values.** Band 1, times its scale plus its offset, in metres (a band unit of feet is
  converted; another unit is refused); nodata, the dataset's mask and NaN are holes; values
  beyond :data:`MAX_ELEVATION` are absurd, taken as holes and counted.
- **Memory.** The grid is read block by block (the file's own tiles, else 256 x 256 windows)
  into a least-recently-used cache of ``max_memory_mb``, and GDAL's own block cache is held to
  :data:`GDAL_CACHE_MB` while it reads; queries are answered from a window assembled from the
  cached blocks around them (reused while the track stays inside it), so a 20,000 x 20,000 grid
  costs the blocks along the track, never the grid.
- **Bad files.** Not a GeoTIFF, no georeferencing, no numeric band, an unknown unit or CRS:
  :class:`~sss_canonical_ros.errors.BathymetryError` in one line. A block that cannot be read
  (a truncated file) is a hole, counted, with one note.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sss_canonical_ros.core.elevation import FloatArray, GridElevation, bilinear_pixels
from sss_canonical_ros.errors import BathymetryError
from sss_canonical_ros.io.crs import parse_crs

__all__ = [
    "GDAL_CACHE_MB",
    "MAX_ELEVATION",
    "Bathymetry",
    "BathymetryCounts",
    "write_dem_geotiff",
]

#: An elevation beyond this (m, either way) is absurd: deeper than any ocean, higher than any
#: mountain (core/altitude.py's ALTITUDE_RANGE has the same bound).
MAX_ELEVATION = 12_000.0
#: GDAL's block cache while this module reads (MiB): the blocks are cached here, not twice.
GDAL_CACHE_MB = 16
_DEFAULT_BLOCK = 256
_FEET = {"ft": 0.3048, "foot": 0.3048, "feet": 0.3048, "international foot": 0.3048,
         "us-ft": 1200.0 / 3937.0, "us survey foot": 1200.0 / 3937.0,
         "ftus": 1200.0 / 3937.0, "us_survey_foot": 1200.0 / 3937.0}
_METRES = {"", "m", "metre", "meter", "metres", "meters"}


@dataclass
class BathymetryCounts:
    """What reading the DEM met so far."""

    blocks_read: int = 0
    unreadable_blocks: int = 0
    absurd_cells: int = 0
    evictions: int = 0
    windows: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts by name."""
        return dict(self.__dict__)


@dataclass
class _Frame:
    """Poses' frame -> the DEM's pixels: an affine map, or pyproj first."""

    inverse: tuple[float, float, float, float, float, float]  # (a, b, c, d, e, f) of ~T
    cell: float  # a pixel's side in the DEM's CRS units
    to_dem: Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]] | None = None
    notes: list[str] = field(default_factory=list)

    def pixels(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """``(2, P)`` fractional (col, row) of the points (cell centres at integers)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        y = np.asarray(y, dtype=np.float64).reshape(-1)
        if self.to_dem is not None:
            x, y = self._projected(x, y, self.cell)
        a, b, c, d, e, f = self.inverse
        out = np.empty((2, x.shape[0]))
        np.multiply(x, a, out=out[0])
        out[0] += y * b
        out[0] += c - 0.5
        np.multiply(x, d, out=out[1])
        out[1] += y * e
        out[1] += f - 0.5
        return out

    def _projected(self, x: FloatArray, y: FloatArray, cell: float
                   ) -> tuple[FloatArray, FloatArray]:
        """The points in the DEM's CRS: a local affine map fitted on three points and checked
        at the query's corners (to a hundredth of a cell), else every point through pyproj."""
        assert self.to_dem is not None
        finite = np.isfinite(x) & np.isfinite(y)
        if not finite.any():
            return x, y
        x0, x1 = float(x[finite].min()), float(x[finite].max())
        y0, y1 = float(y[finite].min()), float(y[finite].max())
        span = max(x1 - x0, y1 - y0, 1.0)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        probe_x = np.array([cx, cx + span, cx, x0, x1, x0, x1])
        probe_y = np.array([cy, cy, cy + span, y0, y0, y1, y1])
        px, py = self.to_dem(probe_x, probe_y)
        jx = np.array([px[1] - px[0], px[2] - px[0]]) / span
        jy = np.array([py[1] - py[0], py[2] - py[0]]) / span
        ax = px[0] + jx[0] * (probe_x[3:] - cx) + jx[1] * (probe_y[3:] - cy)
        ay = py[0] + jy[0] * (probe_x[3:] - cx) + jy[1] * (probe_y[3:] - cy)
        if np.all(np.isfinite(px)) and max(np.abs(ax - px[3:]).max(),
                                           np.abs(ay - py[3:]).max()) < 0.01 * cell:
            dx, dy = x - cx, y - cy
            return px[0] + jx[0] * dx + jx[1] * dy, py[0] + jy[0] * dx + jy[1] * dy
        return self.to_dem(x, y)


def _unit_factor(unit: str | None, path: Path) -> float:
    name = (unit or "").strip().lower()
    if name in _METRES:
        return 1.0
    if name in _FEET:
        return _FEET[name]
    raise BathymetryError(f"{path}: elevations in {unit!r}; give them in metres or feet")


class Bathymetry:
    """A GeoTIFF DEM in the poses' frame, read in bounded memory (module docstring).

    Args:
        path: the GeoTIFF.
        poses_crs: the poses' CRS (``EPSG:32633``, anything pyproj reads), a local frame id
            (``map``: no CRS), or None: the poses are in the DEM's own CRS or metres.
        max_memory_mb: the block cache's size (the query window is held to a quarter of it).

    Raises :class:`~sss_canonical_ros.errors.BathymetryError` (one line) for a file it cannot
    use. Use it as a context manager, or :meth:`close` it.
    """

    def __init__(self, path: str | Path, poses_crs: str | None = None, *,
                 max_memory_mb: float = 64.0) -> None:
        import rasterio
        from rasterio.errors import RasterioError

        self.path = Path(path)
        if not self.path.is_file():
            raise BathymetryError(f"{self.path}: no such file")
        self.counts = BathymetryCounts()
        try:
            with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB):
                self._ds = rasterio.open(self.path)
        except RasterioError as e:
            raise BathymetryError(f"{self.path}: not a readable GeoTIFF ({_one_line(e)})") \
                from None
        try:
            self._setup(poses_crs, max_memory_mb)
        except BaseException:
            self._ds.close()
            raise

    def _setup(self, poses_crs: str | None, max_memory_mb: float) -> None:
        ds = self._ds
        if ds.count < 1 or np.dtype(ds.dtypes[0]).kind not in "uif":
            raise BathymetryError(f"{self.path}: no numeric band (dtype {ds.dtypes[0]})")
        t = ds.transform
        if t.is_identity or not (math.isfinite(t.determinant) and t.determinant != 0):
            raise BathymetryError(f"{self.path}: no georeferencing (no geotransform); cannot "
                                  f"place it")
        if ds.width < 2 or ds.height < 2:
            raise BathymetryError(f"{self.path}: {ds.width} x {ds.height} cells; a DEM needs "
                                  f"at least 2 x 2")
        self.notes: list[str] = []
        if ds.count > 1:
            self.notes.append(f"{self.path}: {ds.count} bands; band 1 taken as the elevation")
        self._scale = float(ds.scales[0] or 1.0) * _unit_factor(ds.units[0], self.path)
        self._offset = float(ds.offsets[0] or 0.0) * _unit_factor(ds.units[0], self.path)
        self.crs = ds.crs.to_string() if ds.crs is not None else ""
        self._frame = self._frame_for(poses_crs)
        self.notes.extend(self._frame.notes)
        tiles = ds.block_shapes[0]
        if tiles[1] >= ds.width:  # strips, not tiles: read windows of a square of our own
            tiles = (_DEFAULT_BLOCK, _DEFAULT_BLOCK)
        self._block = (int(tiles[0]), int(tiles[1]))
        block_mb = self._block[0] * self._block[1] * 4 / 2**20
        if not (math.isfinite(max_memory_mb) and max_memory_mb > 4 * block_mb):
            raise BathymetryError(f"max_memory_mb must exceed four blocks ({4 * block_mb:g} "
                                  f"MiB), got {max_memory_mb!r}")
        self._max_blocks = max(4, int(0.75 * max_memory_mb / block_mb))
        self._max_window = int(0.25 * max_memory_mb * 2**20 / 4)  # cells of float32
        self._blocks: OrderedDict[tuple[int, int], npt.NDArray[np.float32]] = OrderedDict()
        self._window: npt.NDArray[np.float32] | None = None
        self._window_box = (0, 0, 0, 0)  # row0, col0, rows, cols
        self._cell = self._cell_in_poses_frame()
        self._warned: set[str] = set()

    def _frame_for(self, poses_crs: str | None) -> _Frame:
        t = self._ds.transform
        a, b, c, d, e, f = (~t)[:6]
        inverse = (a, b, c, d, e, f)
        cell = min(math.hypot(t.a, t.d), math.hypot(t.b, t.e))
        dem_crs = self._ds.crs
        if dem_crs is None:
            note = f"{self.path}: no CRS; taken in the poses' own metres"
            return _Frame(inverse, cell, None, [note] if poses_crs else [])
        if poses_crs is None:
            return _Frame(inverse, cell)
        target = parse_crs(poses_crs)
        if target is None:
            raise BathymetryError(
                f"{self.path} is in {dem_crs.to_string()} but the poses are in "
                f"{poses_crs!r}, which has no CRS: give a DEM without CRS in that frame's "
                f"metres, or poses with a CRS")
        if target == dem_crs:
            return _Frame(inverse, cell)
        return _Frame(inverse, cell, self._transformer(target, dem_crs))

    def _transformer(self, source: Any, target: Any
                     ) -> Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
        from pyproj import Transformer
        from pyproj.exceptions import ProjError

        try:
            transformer = Transformer.from_crs(source, target, always_xy=True)
        except ProjError as e:
            raise BathymetryError(f"{self.path}: cannot transform from the poses' "
                                  f"{source.to_string()} to its {target.to_string()} "
                                  f"({_one_line(e)})") from None

        def to_dem(x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
            ex, ey = transformer.transform(x, y, errcheck=False)
            ex, ey = np.asarray(ex, dtype=np.float64), np.asarray(ey, dtype=np.float64)
            bad = ~(np.isfinite(ex) & np.isfinite(ey))
            if bad.any():  # pyproj's inf: outside the projection's domain
                ex, ey = np.where(bad, np.nan, ex), np.where(bad, np.nan, ey)
            return ex, ey

        self._from_dem = Transformer.from_crs(target, source, always_xy=True)
        return to_dem

    def _cell_in_poses_frame(self) -> float:
        """The finer pixel axis's length in the poses' frame (m), at the DEM's centre."""
        t = self._ds.transform
        col, row = self._ds.width / 2.0, self._ds.height / 2.0
        if self._frame.to_dem is None:
            return float(min(math.hypot(t.a, t.d), math.hypot(t.b, t.e)))
        points = [t @ (col, row), t @ (col + 1, row), t @ (col, row + 1)]
        xs, ys = self._from_dem.transform([p[0] for p in points], [p[1] for p in points])
        if not all(math.isfinite(v) for v in (*xs, *ys)):
            raise BathymetryError(f"{self.path}: its centre does not transform to the poses' "
                                  f"CRS; cannot place it")
        return float(min(math.hypot(xs[1] - xs[0], ys[1] - ys[0]),
                         math.hypot(xs[2] - xs[0], ys[2] - ys[0])))

    # -- the ElevationModel ----------------------------------------------------------------

    @property
    def cell_size(self) -> float:
        """The DEM's finer cell side in the poses' frame, m."""
        return self._cell

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the grid."""
        return (int(self._ds.height), int(self._ds.width))

    def heights(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Bilinear elevation (m, up) at points of the poses' frame; NaN off the DEM, in holes."""
        shape = np.shape(x)
        return self._lookup(self._frame.pixels(x, y)).reshape(shape)

    def _lookup(self, pixel: FloatArray) -> FloatArray:
        rows, cols = self.shape
        lo, hi = pixel.min(axis=1), pixel.max(axis=1)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):  # some point is NaN
            finite = np.isfinite(pixel).all(axis=0)
            if not finite.any():
                return np.full(pixel.shape[1], np.nan)
            lo, hi = pixel[:, finite].min(axis=1), pixel[:, finite].max(axis=1)
        c_lo, r_lo = float(lo[0]), float(lo[1])
        c_hi, r_hi = float(hi[0]), float(hi[1])
        on_grid = c_lo >= -0.5 and r_lo >= -0.5 and c_hi <= cols - 0.5 and r_hi <= rows - 0.5
        # The cells any of them needs (one more each way for the bilinear), inside the grid.
        r0, c0 = max(0, math.floor(r_lo) - 1), max(0, math.floor(c_lo) - 1)
        r1, c1 = min(rows, math.ceil(r_hi) + 2), min(cols, math.ceil(c_hi) + 2)
        if r1 - r0 < 1 or c1 - c0 < 1:  # all off the grid
            return np.full(pixel.shape[1], np.nan)
        window = self._window_over(r0, c0, r1, c1)
        if window is None:  # too large a query for one window: by blocks
            return self._by_blocks(pixel)
        # The window holds every query point inside the grid (with a margin), so a point
        # within half a cell of its edge is at the grid's own edge.
        wr0, wc0 = self._window_box[:2]
        pixel[0] -= wc0
        pixel[1] -= wr0
        return bilinear_pixels(window, pixel, True if on_grid else None)

    def _window_over(self, r0: int, c0: int, r1: int, c1: int
                     ) -> npt.NDArray[np.float32] | None:
        """The current window when it holds rows ``[r0, r1)``, columns ``[c0, c1)``, else a new
        one around them (with a margin, so that a track moves on inside it); None when they
        alone exceed the window's budget."""
        wr0, wc0, wrows, wcols = self._window_box
        if (self._window is not None and r0 >= wr0 and c0 >= wc0 and r1 <= wr0 + wrows
                and c1 <= wc0 + wcols):
            return self._window
        height, width = r1 - r0, c1 - c0
        if height * width > self._max_window:
            return None
        rows, cols = self.shape
        margin_r = max(32, height // 2)
        margin_c = max(32, width // 2)
        while (height + 2 * margin_r) * (width + 2 * margin_c) > self._max_window and (
                margin_r > 2 or margin_c > 2):
            margin_r, margin_c = max(2, margin_r // 2), max(2, margin_c // 2)
        wr0, wc0 = max(0, r0 - margin_r), max(0, c0 - margin_c)
        wr1, wc1 = min(rows, r1 + margin_r), min(cols, c1 + margin_c)
        self._window = None  # the old one goes before the new one is made
        self._window = self._assemble(wr0, wc0, wr1, wc1)
        self._window_box = (wr0, wc0, wr1 - wr0, wc1 - wc0)
        self.counts.windows += 1
        return self._window

    def _assemble(self, r0: int, c0: int, r1: int, c1: int) -> npt.NDArray[np.float32]:
        """Rows ``[r0, r1)``, columns ``[c0, c1)`` of the grid from the cached blocks."""
        bh, bw = self._block
        out = np.empty((r1 - r0, c1 - c0), dtype=np.float32)
        for bi in range(r0 // bh, (r1 - 1) // bh + 1):
            for bj in range(c0 // bw, (c1 - 1) // bw + 1):
                block = self._block_at(bi, bj)
                rs, cs = bi * bh, bj * bw
                a0, a1 = max(r0, rs), min(r1, rs + block.shape[0])
                b0, b1 = max(c0, cs), min(c1, cs + block.shape[1])
                out[a0 - r0:a1 - r0, b0 - c0:b1 - c0] = block[a0 - rs:a1 - rs, b0 - cs:b1 - cs]
        return out

    def _by_blocks(self, pixel: FloatArray) -> FloatArray:
        """Bilinear heights gathered cell by cell from the blocks (a query too wide for one
        window: a very fine DEM under a long swath)."""
        rows, cols = self.shape
        inside = ((pixel[0] >= -0.5) & (pixel[0] <= cols - 0.5)
                  & (pixel[1] >= -0.5) & (pixel[1] <= rows - 0.5))
        p = np.where(inside, pixel, 0.0)
        np.clip(p[0], 0.0, cols - 1.0, out=p[0])
        np.clip(p[1], 0.0, rows - 1.0, out=p[1])
        c0 = np.minimum(p[0].astype(np.intp), cols - 2)
        r0 = np.minimum(p[1].astype(np.intp), rows - 2)
        fc, fr = p[0] - c0, p[1] - r0
        z = [self._cells(r0 + dr, c0 + dc) for dr in (0, 1) for dc in (0, 1)]
        top = z[0] * (1 - fc) + z[1] * fc
        bottom = z[2] * (1 - fc) + z[3] * fc
        out: FloatArray = top * (1 - fr) + bottom * fr
        out[~inside] = np.nan
        return out

    def _cells(self, r: npt.NDArray[np.intp], c: npt.NDArray[np.intp]) -> FloatArray:
        bh, bw = self._block
        key = (r // bh) * (self.shape[1] // bw + 2) + c // bw
        out = np.empty(r.shape[0])
        for k in np.unique(key).tolist():
            sel = key == k
            bi, bj = int(r[sel][0]) // bh, int(c[sel][0]) // bw
            block = self._block_at(bi, bj)
            out[sel] = block[r[sel] - bi * bh, c[sel] - bj * bw]
        return out

    def _block_at(self, bi: int, bj: int) -> npt.NDArray[np.float32]:
        """Block ``(bi, bj)`` in metres (NaN holes), from the cache or the file."""
        key = (bi, bj)
        block = self._blocks.get(key)
        if block is not None:
            self._blocks.move_to_end(key)
            return block
        block = self._read_block(bi, bj)
        self._blocks[key] = block
        if len(self._blocks) > self._max_blocks:
            self._blocks.popitem(last=False)
            self.counts.evictions += 1
        return block

    def _read_block(self, bi: int, bj: int) -> npt.NDArray[np.float32]:
        import rasterio
        from rasterio.errors import RasterioError
        from rasterio.windows import Window

        bh, bw = self._block
        rows, cols = self.shape
        h, w = min(bh, rows - bi * bh), min(bw, cols - bj * bw)
        try:
            with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB):
                raw = self._ds.read(1, window=Window(bj * bw, bi * bh, w, h), masked=True)
        except RasterioError as e:
            self.counts.unreadable_blocks += 1
            self._note_once("unreadable", f"{self.path}: a block cannot be read "
                            f"({_one_line(e)}): its cells are holes (a truncated file?)")
            return np.full((h, w), np.nan, dtype=np.float32)
        self.counts.blocks_read += 1
        block = np.ma.filled(raw.astype(np.float64), np.nan)
        if self._scale != 1.0 or self._offset != 0.0:
            block = block * self._scale + self._offset
        with np.errstate(invalid="ignore"):
            absurd = np.abs(block) > MAX_ELEVATION
        if absurd.any():
            n = int(np.count_nonzero(absurd))
            self.counts.absurd_cells += n
            block[absurd] = np.nan
            self._note_once("absurd", f"{self.path}: elevations beyond +-{MAX_ELEVATION:g} m "
                            f"taken as holes")
        return block.astype(np.float32)

    def _note_once(self, key: str, line: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.notes.append(line)

    # -- the file --------------------------------------------------------------------------

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(west, south, east, north)`` of the grid in its own CRS (or frame)."""
        b = self._ds.bounds
        return (float(b.left), float(b.bottom), float(b.right), float(b.top))

    def close(self) -> None:
        """Close the file and drop the cache."""
        self._blocks.clear()
        self._window = None
        self._ds.close()

    def __enter__(self) -> Bathymetry:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def write_dem_geotiff(path: str | Path, dem: GridElevation, crs: str = "", *,
                      overwrite: bool = False, tile: int = 256) -> Path:
    """Write ``dem`` as a tiled float32 GeoTIFF (DEFLATE, NaN nodata) in ``crs`` (a CRS pyproj
    reads; "" or a frame id: none), north up. Refuses an existing file unless ``overwrite``."""
    import rasterio
    from rasterio.transform import Affine

    path = Path(path)
    if path.exists() and not overwrite:
        raise BathymetryError(f"{path} exists; refusing to overwrite it")
    rows, cols = dem.shape
    profile = {
        "driver": "GTiff", "dtype": "float32", "count": 1, "nodata": float("nan"),
        "width": cols, "height": rows, "crs": parse_crs(crs),
        "transform": Affine(*dem.transform), "tiled": True, "blockxsize": tile,
        "blockysize": tile, "compress": "deflate", "predictor": 3,
    }
    with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB), rasterio.open(path, "w", **profile) as dst:
        dst.write(dem.grid.astype(np.float32)[np.newaxis])
        dst.update_tags(1, units="metre", elevation="up positive")
        dst.set_band_unit(1, "metre")
    return path
