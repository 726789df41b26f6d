"""Elevation models: what the terrain-aware transform asks of a bathymetry grid (DEM).

Elevations are metres, **up positive** (a seafloor 40 m below the datum is -40), at world points
in the poses' frame (docs/spec.md section 6.1: east, north of a projected CRS, or a local
frame's x, y). Numpy only: a GeoTIFF reader with bounded memory lives in ``io/bathymetry.py``
and implements the same :class:`ElevationModel`; :class:`GridElevation` is an in-memory grid
(the simulator's, the tests', a small DEM read whole).

Heights between the grid's nodes are **bilinear** in the four surrounding cell centres; a NaN
among them (a hole, nodata) makes the height NaN, and so does a point outside the grid's extent.
Points between the outermost cell centres and the grid's edge (half a cell) take the height of
the nearest centres: the data covers them.

Pixel convention: pixel ``(row, col)`` covers east ``[west + col*dx, west + (col+1)*dx]`` and
north ``[north - (row+1)*dy, north - row*dy]`` (north up, GDAL's), its centre at fractional
pixel ``(row, col)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

__all__ = [
    "FloatArray",
    "ElevationModel",
    "GridElevation",
    "bilinear",
    "bilinear_pixels",
]

FloatArray = npt.NDArray[np.float64]


@runtime_checkable
class ElevationModel(Protocol):
    """A DEM as the terrain transform sees it (module docstring)."""

    @property
    def cell_size(self) -> float:
        """Size of a grid cell in the poses' frame, m (the finer axis): sets the profile spacing
        and the step of the slopes (core/terrain.py)."""
        ...

    def heights(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Elevation (m, up positive) at world points ``(x, y)`` of the poses' frame, any
        matching shapes; NaN where the DEM does not know it."""
        ...


def bilinear(grid: npt.NDArray[np.floating], col: FloatArray, row: FloatArray) -> FloatArray:
    """Bilinear heights of ``grid`` ``(rows, cols)`` (at least 2 x 2) at fractional pixel
    positions (centres at integers) of any matching shapes: NaN outside
    ``[-0.5, cols - 0.5] x [-0.5, rows - 0.5]`` or next to a NaN node.

    >>> g = np.array([[0.0, 1.0], [2.0, 3.0]])
    >>> bilinear(g, np.array([0.5, 0.0, -0.4, 2.0]), np.array([0.5, 1.0, 0.0, 0.0])).tolist()
    [1.5, 2.0, 0.0, nan]
    """
    shape = np.shape(col)
    pixel = np.empty((2,) + shape)
    pixel[0], pixel[1] = col, row
    return bilinear_pixels(grid, pixel.reshape(2, -1)).reshape(shape)


def bilinear_pixels(grid: npt.NDArray[np.floating], pixel: FloatArray,
                    everywhere: bool | None = None) -> FloatArray:
    """:func:`bilinear` of ``(2, P)`` pixel positions (row 0 columns, row 1 rows) -> ``(P,)``;
    ``pixel`` is used as scratch. ``everywhere``: the caller knows every position is finite
    and on the grid (True) or not (False); None: look."""
    rows, cols = grid.shape
    top_left = np.array([[cols - 1.0], [rows - 1.0]])
    if everywhere is None:
        lo, hi = pixel.min(axis=1), pixel.max(axis=1)
        everywhere = bool(lo[0] >= -0.5 and lo[1] >= -0.5 and hi[0] <= cols - 0.5
                          and hi[1] <= rows - 0.5)  # False with a NaN
    inside = None
    if not everywhere:  # NaN or far positions must not index the grid
        inside = (pixel >= -0.5).all(axis=0) & (pixel <= top_left + 0.5).all(axis=0)
        np.copyto(pixel, 0.0, where=~inside)
    np.maximum(pixel, 0.0, out=pixel)
    np.minimum(pixel, top_left, out=pixel)
    corner = pixel.astype(np.intp)  # the cell's top-left node: its right and lower exist
    np.minimum(corner, top_left.astype(np.intp) - 1, out=corner)
    pixel -= corner  # the fractions
    index = corner[1] * cols
    index += corner[0]
    corners = grid.reshape(-1).take(index + np.array([[0], [1], [cols], [cols + 1]]))
    z: FloatArray = corners.astype(np.float64, copy=False)  # a float32 grid: float64 math
    upper, lower = z[0::2], z[1::2]  # (2, P): the top and bottom rows, left and right
    lower -= upper
    lower *= pixel[0]
    upper += lower  # the top and bottom rows interpolated across
    out: FloatArray = upper[1] - upper[0]
    out *= pixel[1]
    out += upper[0]
    if inside is not None:
        out[~inside] = np.nan
    return out


class GridElevation:
    """A north-up elevation grid held in memory, an :class:`ElevationModel`.

    Args:
        heights: ``(rows, cols)`` elevation, m, up positive (NaN: unknown); at least 2 x 2.
        west: east coordinate of the grid's left edge (m, poses' frame).
        north: north coordinate of the grid's top edge.
        cell: cell size ``dx`` (and ``dy`` unless ``cell_y`` is given), m.

    >>> dem = GridElevation(np.full((3, 4), -40.0), west=100.0, north=200.0, cell=2.0)
    >>> dem.heights(np.array([101.0, 107.0, 99.0]), np.array([199.0, 195.0, 199.0])).tolist()
    [-40.0, -40.0, nan]
    >>> dem.bounds
    (100.0, 194.0, 108.0, 200.0)
    """

    def __init__(self, heights: npt.ArrayLike, west: float, north: float, cell: float,
                 cell_y: float | None = None) -> None:
        grid = np.ascontiguousarray(heights, dtype=np.float64)
        if grid.ndim != 2 or grid.shape[0] < 2 or grid.shape[1] < 2:
            raise ValueError(f"an elevation grid must be 2-D and at least 2 x 2, got shape "
                             f"{grid.shape}")
        dy = cell if cell_y is None else cell_y
        for name, value in (("west", west), ("north", north), ("cell", cell), ("cell_y", dy)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if not (cell > 0 and dy > 0):
            raise ValueError(f"cell sizes must be > 0, got {cell!r}, {dy!r}")
        self.grid = grid
        self.west, self.north = float(west), float(north)
        self.dx, self.dy = float(cell), float(dy)

    @classmethod
    def from_function(cls, elevation: Callable[[FloatArray, FloatArray], FloatArray],
                      bounds: tuple[float, float, float, float], cell: float) -> GridElevation:
        """The grid of ``cell`` m covering ``bounds`` ``(west, south, east, north)``, each node
        ``elevation(x, y)`` at its cell centre (the simulator's DEM)."""
        west, south, east, north = bounds
        cols = max(2, math.ceil((east - west) / cell - 1e-9))
        rows = max(2, math.ceil((north - south) / cell - 1e-9))
        x = west + cell * (np.arange(cols) + 0.5)
        y = north - cell * (np.arange(rows) + 0.5)
        xx, yy = np.meshgrid(x, y)
        return cls(elevation(xx, yy), west, north, cell)

    @property
    def cell_size(self) -> float:
        """The finer of the two cell sizes, m."""
        return min(self.dx, self.dy)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (int(self.grid.shape[0]), int(self.grid.shape[1]))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(west, south, east, north)`` of the grid's edges, m."""
        rows, cols = self.shape
        return (self.west, self.north - rows * self.dy, self.west + cols * self.dx, self.north)

    @property
    def transform(self) -> tuple[float, float, float, float, float, float]:
        """GDAL affine ``(dx, 0, west, 0, -dy, north)``."""
        return (self.dx, 0.0, self.west, 0.0, -self.dy, self.north)

    def pixels(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """``(2, ...)`` fractional ``(col, row)`` of world points (cell centres at integers)."""
        x = np.asarray(x, dtype=np.float64)
        out = np.empty((2,) + x.shape)
        np.subtract(x, self.west + 0.5 * self.dx, out=out[0])
        out[0] *= 1.0 / self.dx
        np.subtract(self.north - 0.5 * self.dy, y, out=out[1])
        out[1] *= 1.0 / self.dy
        return out

    def heights(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Bilinear elevation at world points, NaN outside or next to a hole."""
        pixel = self.pixels(x, y)
        return bilinear_pixels(self.grid, pixel.reshape(2, -1)).reshape(pixel.shape[1:])
