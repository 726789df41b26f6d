"""Canonical rows placed by their poses into a tiled raster, in bounded memory.

**Where a bin lands** (docs/spec.md section 6.1): the bin of display offset ``o`` of a ping at
``(x, y)`` with heading ``psi`` is at ``(x + o cos psi, y - o sin psi)``. Its value goes to the
pixel holding that point.

**No holes between pings.** Pings and bins are spaced by the sonar, pixels by the user, so
consecutive pings of a line are joined by rows interpolated between them (position, heading on
the circle, and values, linearly) until the outermost bins move less than ``resolution / sqrt 2``
from one row to the next (a lattice of points that fine leaves no pixel of the swept strip
empty); bins coarser than that are likewise split across track, within each side (never across
the nadir). Two pings are not joined when either has no pose or the track jumps by more than
``max_gap`` m between them (a new line, a gap in the data): the mosaic stays empty there.
A non-finite value does not count; next to one, the interpolated value is the finite neighbour.
Pixel coordinates are computed in float32 relative to a nearby reference pixel (exact to about
1e-5 px), so a point within that of a pixel edge may fall on either side.

**Blending** (:class:`Blend`):

- ``weighted`` (default): each pixel is the weighted mean of the (interpolated) bins in it,
  weight ``w = s / (s + |o|)``, ``s`` = ``weight_scale`` m (default: a quarter of the swath
  half-width, so the far edge weighs 1/5 of the track). Near-track bins are the better
  measurement (higher signal to noise, less layover from relief), so where lines overlap the
  nearer line dominates while seams are still averaged out.
- ``nearest``: each pixel takes the bin nearest to its own track (smallest ``|o|``) among all
  that fall in it (on a tie, the smaller value, so the result does not depend on the order of
  the inputs): no averaging at all, the sharpest image, visible seams.

**Bounded memory.** The raster is a lattice of ``tile`` x ``tile`` pixel tiles
(``mosaic.grid``). Each chunk of pings is binned with ``numpy.bincount`` into a dense local
box, split into more chunks when the box would exceed :data:`MAX_LOCAL_PIXELS`, then added to
the tiles it touches. At most ``max_tiles`` tiles stay in memory (least recently used first
out); an evicted tile's partial sums are appended to a spool file on disk and merged back when
the raster is written. Memory is therefore bounded by ``max_tiles``, whatever the area; the
spool holds what the tiles hold.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np

from sss_canonical_ros.core.enums import StrEnum
from sss_canonical_ros.mosaic.grid import DEFAULT_TILE, MosaicError, RasterGrid, TileLattice

__all__ = [
    "DEFAULT_MAX_GAP",
    "MAX_LOCAL_PIXELS",
    "Blend",
    "MosaicAccumulator",
    "track_weight",
]

#: Largest local box (px) one chunk is binned into before it is split.
MAX_LOCAL_PIXELS = 1 << 22
#: Largest local chunk of interpolated points.
MAX_POINTS = 1 << 22
#: Two pings farther apart than this (m) are not joined.
DEFAULT_MAX_GAP = 5.0


class Blend(StrEnum):
    """How the bins falling in one pixel make its value (module docstring); a ``str`` enum,
    so a GeoTIFF tag or a manifest holds the plain value."""

    WEIGHTED = "weighted"
    NEAREST = "nearest"


def track_weight(offsets: np.ndarray, scale: float) -> np.ndarray:
    """``s / (s + |o|)``: 1 on the track, 1/2 at ``s`` m from it.

    >>> track_weight(np.array([0.0, -10.0, 30.0]), 10.0).tolist()
    [1.0, 0.5, 0.25]
    """
    return scale / (scale + np.abs(np.asarray(offsets, dtype=np.float64)))


def _wrap180(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


def _fill_lerp(a: np.ndarray, b: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``a + f (b - a)``, the finite one of the two where the other is not finite."""
    out = a + f * (b - a)
    bad = ~np.isfinite(out)
    if bad.any():
        out[bad] = np.where(np.isfinite(a), a, b)[bad]
    return out


class _Tiles:
    """Tile planes ``(a, b)`` in an LRU, evicted ones spooled to disk (module docstring)."""

    def __init__(self, lattice: TileLattice, blend: Blend, max_tiles: int,
                 spool_dir: str | Path | None) -> None:
        self.lattice, self.blend = lattice, blend
        self.max_tiles = max(1, max_tiles)
        self.live: OrderedDict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self.spooled: dict[tuple[int, int], list[int]] = {}
        self._spool_dir = spool_dir
        self._spool: IO[bytes] | None = None
        self._spool_path: str | None = None
        self._spool_end = 0
        self.evictions = 0

    def _empty(self) -> tuple[np.ndarray, np.ndarray]:
        t = self.lattice.tile
        if self.blend is Blend.WEIGHTED:
            return np.zeros((t, t), np.float32), np.zeros((t, t), np.float32)
        return np.full((t, t), np.inf, np.float32), np.full((t, t), np.nan, np.float32)

    def merge(self, into: tuple[np.ndarray, np.ndarray], a: np.ndarray, b: np.ndarray) -> None:
        """Merge planes ``(a, b)`` into ``into`` (same shape), in place."""
        ia, ib = into
        if self.blend is Blend.WEIGHTED:
            ia += a
            ib += b
        else:
            # the lexicographic minimum of (distance, value): the same whatever the order
            better = (a < ia) | ((a == ia) & (b < ib))
            ia[better] = a[better]
            ib[better] = b[better]

    def get(self, key: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        planes = self.live.get(key)
        if planes is not None:
            self.live.move_to_end(key)
            return planes
        planes = self.live[key] = self._empty()
        while len(self.live) > self.max_tiles:
            self._evict()
        return planes

    def _evict(self) -> None:
        key, (a, b) = self.live.popitem(last=False)
        if self._spool is None:
            fd, self._spool_path = tempfile.mkstemp(prefix="sss-mosaic-", suffix=".spool",
                                                    dir=self._spool_dir)
            self._spool = os.fdopen(fd, "w+b")
        spool = self._spool
        spool.seek(self._spool_end)
        spool.write(a.tobytes())
        spool.write(b.tobytes())
        self.spooled.setdefault(key, []).append(self._spool_end)
        self._spool_end += a.nbytes + b.nbytes
        self.evictions += 1

    def keys(self) -> set[tuple[int, int]]:
        return set(self.live) | set(self.spooled)

    def take(self, key: tuple[int, int]) -> tuple[np.ndarray, np.ndarray] | None:
        """The tile's merged planes (memory and spool), removed from the store."""
        planes = self.live.pop(key, None)
        offsets = self.spooled.pop(key, [])
        if planes is None and not offsets:
            return None
        if planes is None:
            planes = self._empty()
        t = self.lattice.tile
        for off in offsets:
            assert self._spool is not None  # offsets exist only once it is open
            self._spool.seek(off)
            raw = np.frombuffer(self._spool.read(8 * t * t), dtype=np.float32)
            self.merge(planes, raw[: t * t].reshape(t, t), raw[t * t :].reshape(t, t))
        return planes

    def close(self) -> None:
        if self._spool is not None:
            self._spool.close()
            self._spool = None
        if self._spool_path is not None:
            Path(self._spool_path).unlink(missing_ok=True)  # our own temporary file
            self._spool_path = None


class MosaicAccumulator:
    """Place canonical pings by their poses; then :meth:`blocks` gives the raster window by
    window (module docstring).

    Args:
        resolution: pixel size, m.
        offsets: ``(W,)`` display offsets of the canonical columns, m, port negative
            (``GroundGrid.display_offsets``).
        blend: :class:`Blend`.
        weight_scale: ``s`` of :func:`track_weight`, m (default: a quarter of the largest
            ``|offset|``).
        max_gap: pings farther apart than this (m) are not joined.
        tile: tile side, px.
        max_memory_mb: the tiles kept in memory, MB (each is ``8 tile^2`` bytes).
        spool_dir: where evicted tiles go (default: the system's temporary folder).
    """

    def __init__(self, resolution: float, offsets: np.ndarray, *, blend: Blend = Blend.WEIGHTED,
                 weight_scale: float | None = None, max_gap: float = DEFAULT_MAX_GAP,
                 tile: int = DEFAULT_TILE, max_memory_mb: float = 256.0,
                 spool_dir: str | Path | None = None) -> None:
        self.lattice = TileLattice(float(resolution), tile)
        self.offsets = np.asarray(offsets, dtype=np.float64)
        if self.offsets.ndim != 1 or self.offsets.size < 2:
            raise MosaicError("a canonical row needs at least two columns with offsets")
        self.blend = Blend(blend)
        reach = float(np.nanmax(np.abs(self.offsets)))
        self.weight_scale = float(weight_scale) if weight_scale else max(reach / 4.0, 1e-6)
        if not (math.isfinite(self.weight_scale) and self.weight_scale > 0):
            raise MosaicError(f"weight scale must be positive, got {weight_scale}")
        self.max_gap = float(max_gap)
        self.step = self.lattice.resolution / math.sqrt(2.0)
        self._layouts: dict[bytes, tuple] = {}
        self._use(self.offsets)
        tile_bytes = 8 * tile * tile
        self._tiles = _Tiles(self.lattice, self.blend,
                             int(max_memory_mb * 1e6 // tile_bytes), spool_dir)
        self._held: tuple[np.ndarray, float, float, float] | None = None
        self._bounds = [math.inf, math.inf, -math.inf, -math.inf]  # row, col min; row, col max
        self.pings = 0
        self.points = 0

    # -- columns ---------------------------------------------------------------------------

    def _use(self, offsets: np.ndarray) -> None:
        """Make ``offsets`` the columns of the rows added next (layouts are kept per grid)."""
        key = offsets.tobytes()
        layout = self._layouts.get(key)
        if layout is None:
            self.offsets = offsets
            self._cols, self._col_w = self._columns()
            col_off = self._interp_cols(offsets[np.newaxis, :])[0]
            layout = self._layouts[key] = (
                offsets, self._cols, self._col_w, col_off, track_weight(col_off, self.weight_scale),
                np.abs(col_off), (col_off / self.lattice.resolution).astype(np.float32),
                float(np.max(np.abs(col_off))))
        (self.offsets, self._cols, self._col_w, self._col_off, self._weights, self._dist,
         self._col_scaled, self._reach) = layout

    def _columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Fractional column positions: the bins, split within each side when too coarse."""
        o = self.offsets
        w = o.size
        spacing = np.abs(np.diff(o))
        sides = np.sign(o)
        starts, fracs = [], []
        for c in range(w):
            same_side = c + 1 < w and sides[c] == sides[c + 1]
            k = int(math.ceil(spacing[c] / self.step)) if same_side else 1
            k = max(k, 1)
            starts.append(np.full(k, c))
            fracs.append(np.arange(k) / k)
        return np.concatenate(starts), np.concatenate(fracs)

    def _interp_cols(self, rows: np.ndarray) -> np.ndarray:
        if self._cols.size == rows.shape[1]:
            return rows
        c0 = self._cols
        c1 = np.minimum(c0 + 1, rows.shape[1] - 1)
        f = self._col_w[np.newaxis, :]
        return _fill_lerp(rows[:, c0], rows[:, c1], f)

    # -- adding pings ----------------------------------------------------------------------

    def add(self, rows: np.ndarray, x: np.ndarray, y: np.ndarray, heading_deg: np.ndarray,
            offsets: np.ndarray | None = None) -> None:
        """Consecutive pings of one line: ``(N, W)`` canonical rows and their ``(N,)`` poses.

        A ping with a NaN pose is left out (and not joined to its neighbours). The last ping is
        held back to be joined to the first of the next call; :meth:`end_line` ends the line.
        ``offsets`` gives rows of another ground grid than the last call's (which ends the
        line); None keeps the last.
        """
        if offsets is not None:
            offsets = np.asarray(offsets, dtype=np.float64)
            if offsets.ndim != 1 or offsets.size < 2:
                raise MosaicError("a canonical row needs at least two columns with offsets")
            if offsets.shape != self.offsets.shape or not np.array_equal(offsets, self.offsets):
                self.end_line()
                self._use(offsets)
        rows = np.asarray(rows, dtype=np.float32)
        if rows.ndim != 2 or rows.shape[1] != self.offsets.size:
            raise MosaicError(f"canonical rows must be (N, {self.offsets.size}), got "
                              f"{rows.shape}")
        h: np.ndarray  # numpy 2.2's and 2.4's stubs give reshape(-1) different shapes
        x, y, h = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (x, y, heading_deg))
        if not (x.size == y.size == h.size == rows.shape[0]):
            raise MosaicError("one pose per canonical row is needed")
        self.pings += rows.shape[0]
        rows = self._interp_cols(rows)
        if self._held is not None:
            hr, hx, hy, hh = self._held
            rows = np.concatenate([hr[np.newaxis], rows])
            x, y, h = (np.concatenate([[a], b]) for a, b in ((hx, x), (hy, y), (hh, h)))
        if rows.shape[0] == 0:
            return
        self._held = (rows[-1].copy(), float(x[-1]), float(y[-1]), float(h[-1]))
        if rows.shape[0] > 1:
            self._place(rows, x, y, h)

    def end_line(self) -> None:
        """The held last ping is placed on its own; the next :meth:`add` starts a new line."""
        if self._held is not None:
            r, x, y, h = self._held
            self._held = None
            self._place(r[np.newaxis], np.array([x]), np.array([y]), np.array([h]), last=True)

    def _place(self, rows: np.ndarray, x: np.ndarray, y: np.ndarray, h: np.ndarray,
               last: bool = False) -> None:
        """Rows ``0 .. N-2`` (all of them when ``last``) with the rows joining them to the next."""
        n = rows.shape[0]
        gaps = n if last else n - 1
        if gaps <= 0:
            return
        # sub-rows per gap: enough that the outermost bins move < step between rows
        if n > 1:
            dx, dy = np.diff(x), np.diff(y)
            jump = np.hypot(dx, dy)
            turn = np.radians(np.abs(_wrap180(np.diff(h))))
            k = np.ceil((jump + turn * self._reach) / self.step)
            joined = np.isfinite(k) & (jump <= self.max_gap)
            k = np.where(joined, np.maximum(k, 1.0), 1.0).astype(np.int64)
        else:
            k = np.zeros(0, dtype=np.int64)
        if last:
            k = np.concatenate([k, [1]])
        k = k[:gaps]
        # split into chunks of bounded point count
        width = rows.shape[1]
        per_row = np.maximum(1, MAX_POINTS // width)
        cum = np.cumsum(k)
        start = 0
        while start < gaps:
            base = cum[start - 1] if start else 0
            end = int(np.searchsorted(cum, base + per_row, side="right"))
            end = min(max(end, start + 1), gaps)
            self._place_chunk(rows, x, y, h, start, end, k[start:end])
            start = end

    def _place_chunk(self, rows, x, y, h, start: int, end: int, k: np.ndarray) -> None:
        gap = np.repeat(np.arange(start, end), k)
        first = np.repeat(np.cumsum(k) - k, k)
        f = (np.arange(gap.size) - first) / np.repeat(k, k)
        i1 = np.minimum(gap + 1, rows.shape[0] - 1)
        px = x[gap] + f * (x[i1] - x[gap])
        py = y[gap] + f * (y[i1] - y[gap])
        ph = h[gap] + f * _wrap180(h[i1] - h[gap])
        posed = np.isfinite(px) & np.isfinite(py) & np.isfinite(ph)
        if not posed.all():
            gap, i1, f, px, py, ph = (a[posed] for a in (gap, i1, f, px, py, ph))
            if gap.size == 0:
                return
        vals = rows[gap]  # a copy
        needs = f > 0
        if needs.any():
            vals[needs] = _fill_lerp(rows[gap[needs]], rows[i1[needs]],
                                     f[needs, np.newaxis].astype(np.float32))
        # Lattice coordinates relative to a reference pixel, in float32 (exact enough near it).
        inv = 1.0 / self.lattice.resolution
        cref, rref = math.floor(px[0] * inv), math.floor(-py[0] * inv)
        psi = np.radians(ph)
        o = self._col_scaled
        col = np.multiply.outer(np.cos(psi).astype(np.float32), o)
        col += (px * inv - cref).astype(np.float32)[:, np.newaxis]
        row = np.multiply.outer(np.sin(psi).astype(np.float32), o)
        row += (-py * inv - rref).astype(np.float32)[:, np.newaxis]
        np.floor(col, out=col)
        np.floor(row, out=row)
        finite = np.isfinite(vals)
        self.points += int(np.count_nonzero(finite))
        if self.blend is Blend.WEIGHTED:
            w = np.where(finite, self._weights[np.newaxis, :], 0.0)
        else:
            w = np.where(finite, self._dist[np.newaxis, :], np.inf)
        vals[~finite] = 0.0
        self._bin(row, col, vals, w, rref, cref)

    def _bin(self, row: np.ndarray, col: np.ndarray, v: np.ndarray, w: np.ndarray,
             rref: int, cref: int) -> None:
        """Bin points (whole-valued float32 local lattice ``row``, ``col``, plus ``(rref,
        cref)``) into the tiles.

        ``w`` (float64) is the weight (weighted; 0: no data) or the distance to track (nearest;
        inf: no data)."""
        if row.size == 0:
            return
        r0, r1, c0, c1 = (int(f(a)) for a in (row, col) for f in (np.min, np.max))
        hh, ww = r1 - r0 + 1, c1 - c0 + 1
        if hh * ww > MAX_LOCAL_PIXELS and row.size > 1:
            axis = 0 if row.shape[0] > 1 else 1  # split the pings, else the columns
            half = row.shape[axis] // 2
            for part in (slice(None, half), slice(half, None)):
                sl = (part, slice(None)) if axis == 0 else (slice(None), part)
                self._bin(row[sl], col[sl], v[sl], w[sl], rref, cref)
            return
        # whole numbers below 2^24 (MAX_LOCAL_PIXELS): exact in float32
        flat = row - np.float32(r0)
        flat *= np.float32(ww)
        flat += col
        flat -= np.float32(c0)
        idx = flat.astype(np.intp).ravel()
        if self.blend is Blend.WEIGHTED:
            wf = w.ravel()
            fa = np.bincount(idx, weights=wf, minlength=hh * ww)
            fb = np.bincount(idx, weights=(w * v).ravel(), minlength=hh * ww)
            has = fa > 0
        else:
            d = w.ravel()
            fa = np.full(hh * ww, np.inf)
            np.minimum.at(fa, idx, d)
            win = (d <= fa[idx]) & np.isfinite(d)
            fb = np.full(hh * ww, np.inf)
            np.minimum.at(fb, idx[win], v.ravel()[win])  # ties: the smaller value, as merge
            has = np.isfinite(fa)
            fb[~has] = np.nan
        has2 = has.reshape(hh, ww)
        rows_with = np.flatnonzero(has2.any(axis=1))
        if rows_with.size == 0:
            return
        cols_with = np.flatnonzero(has2.any(axis=0))
        R0, C0 = rref + r0, cref + c0
        b = self._bounds
        b[0], b[2] = min(b[0], R0 + rows_with[0]), max(b[2], R0 + rows_with[-1])
        b[1], b[3] = min(b[1], C0 + cols_with[0]), max(b[3], C0 + cols_with[-1])
        self._to_tiles(R0, C0, fa.reshape(hh, ww).astype(np.float32),
                       fb.reshape(hh, ww).astype(np.float32))

    def _to_tiles(self, r0: int, c0: int, pa: np.ndarray, pb: np.ndarray) -> None:
        t = self.lattice.tile
        hh, ww = pa.shape
        empty = 0.0 if self.blend is Blend.WEIGHTED else np.inf
        for ti in range(r0 // t, (r0 + hh - 1) // t + 1):
            for tj in range(c0 // t, (c0 + ww - 1) // t + 1):
                ra, rb = max(ti * t, r0), min((ti + 1) * t, r0 + hh)
                ca, cb = max(tj * t, c0), min((tj + 1) * t, c0 + ww)
                sa = pa[ra - r0 : rb - r0, ca - c0 : cb - c0]
                if not np.any(sa != empty):
                    continue
                sb = pb[ra - r0 : rb - r0, ca - c0 : cb - c0]
                planes = self._tiles.get((ti, tj))
                sub = (planes[0][ra - ti * t : rb - ti * t, ca - tj * t : cb - tj * t],
                       planes[1][ra - ti * t : rb - ti * t, ca - tj * t : cb - tj * t])
                self._tiles.merge(sub, sa, sb)

    # -- the raster --------------------------------------------------------------------------

    @property
    def evictions(self) -> int:
        """Tiles written to the spool so far (0: everything fitted in memory)."""
        return self._tiles.evictions

    def grid(self) -> RasterGrid:
        """The smallest raster holding every placed bin (MosaicError when there is none)."""
        self.end_line()
        b = self._bounds
        if not math.isfinite(b[0]):
            raise MosaicError("no canonical bin has a pose and a value: nothing to mosaic")
        return RasterGrid.from_pixel_bounds(self.lattice, int(b[0]), int(b[1]), int(b[2]),
                                            int(b[3]))

    def _final(self, planes: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
        if planes is None:
            return None
        a, b = planes
        if self.blend is Blend.WEIGHTED:
            with np.errstate(invalid="ignore", divide="ignore"):
                return np.where(a > 0, b / a, np.nan).astype(np.float32)
        return np.where(np.isfinite(a), b, np.nan).astype(np.float32)

    def blocks(self, grid: RasterGrid | None = None
               ) -> Iterator[tuple[tuple[int, int, int, int], np.ndarray]]:
        """``((row_off, col_off, height, width), float32 block)`` of the raster, in raster order;
        NaN where no bin fell. Consumes the tiles: call once."""
        grid = grid or self.grid()
        t = self.lattice.tile
        cache: dict[tuple[int, int], np.ndarray | None] = {}
        for r, c, hh, ww in grid.windows():
            R, C = grid.row0 + r, grid.col0 + c
            ti0, ti1 = R // t, (R + hh - 1) // t
            for key in [k for k in cache if k[0] < ti0]:
                del cache[key]  # tile rows above this block row are done
            block = np.full((hh, ww), np.nan, dtype=np.float32)
            for ti in range(ti0, ti1 + 1):
                for tj in range(C // t, (C + ww - 1) // t + 1):
                    if (ti, tj) not in cache:
                        cache[(ti, tj)] = self._final(self._tiles.take((ti, tj)))
                    tile = cache[(ti, tj)]
                    if tile is None:
                        continue
                    ra, rb = max(ti * t, R), min((ti + 1) * t, R + hh)
                    ca, cb = max(tj * t, C), min((tj + 1) * t, C + ww)
                    block[ra - R : rb - R, ca - C : cb - C] = \
                        tile[ra - ti * t : rb - ti * t, ca - tj * t : cb - tj * t]
            yield (r, c, hh, ww), block

    # -- merging accumulators (a mosaic split over many processes) -------------------------

    def pixel_bounds(self) -> tuple[int, int, int, int] | None:
        """``(row min, col min, row max, col max)`` of every placed bin (ends the line), or
        None when no bin was placed."""
        self.end_line()
        b = self._bounds
        if not math.isfinite(b[0]):
            return None
        return int(b[0]), int(b[1]), int(b[2]), int(b[3])

    def tile_keys(self) -> list[tuple[int, int]]:
        """The tiles holding placed bins, in raster order."""
        self.end_line()
        return sorted(self._tiles.keys())

    def take_tile(self, key: tuple[int, int]) -> tuple[np.ndarray, np.ndarray] | None:
        """A tile's partial planes (weighted: weight and weighted-value sums; nearest:
        distance and value), removed from this accumulator: what :meth:`merge_tile` adds."""
        return self._tiles.take(key)

    def merge_tile(self, key: tuple[int, int], a: np.ndarray, b: np.ndarray,
                   bounds: tuple[int, int, int, int]) -> None:
        """Add another accumulator's tile (same resolution, tile size and blend) and the pixel
        bounds of its bins. Sums and minima do not depend on the order: the merged raster is
        the one a single accumulator would make (to float32 rounding of the sums)."""
        self._tiles.merge(self._tiles.get(key), np.asarray(a, np.float32),
                          np.asarray(b, np.float32))
        r = self._bounds
        r[0], r[1] = min(r[0], bounds[0]), min(r[1], bounds[1])
        r[2], r[3] = max(r[2], bounds[2]), max(r[3], bounds[3])

    def close(self) -> None:
        """Remove the spool file."""
        self._tiles.close()

    def __enter__(self) -> MosaicAccumulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
