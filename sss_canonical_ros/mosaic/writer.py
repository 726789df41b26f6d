"""The mosaic as a GeoTIFF (rasterio), written window by window.

float32, NaN as nodata, tiled (``tile`` x ``tile`` blocks, the accumulator's), DEFLATE with the
floating-point predictor, BigTIFF when it may exceed 4 GB, sparse (a block without data is not
written at all, and reads as nodata: a survey of scattered lines costs only its lines), the
CRS and the affine transform of the :class:`~sss_canonical_ros.mosaic.grid.RasterGrid`, and
internal overviews (factors 2, 4, ... down to one tile, averaged) so that GIS viewers and the
PNG preview read a small level.

A CRS that pyproj does not know (a bag's frame id such as ``map``, or ``xtf`` for projected XTF
coordinates of unknown projection) is written as no CRS; the caller is told
(:func:`parse_crs`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sss_canonical_ros.files import GEOTIFF, check_writable_folder, whole_file
from sss_canonical_ros.io.crs import parse_crs
from sss_canonical_ros.mosaic.grid import MosaicError, RasterGrid

if TYPE_CHECKING:
    from sss_canonical_ros.mosaic.accumulate import MosaicAccumulator

__all__ = ["overview_factors", "parse_crs", "write_accumulated", "write_geotiff"]


def overview_factors(grid: RasterGrid) -> list[int]:
    """2, 4, 8, ... while the level is larger than one tile."""
    out, f = [], 2
    while max(grid.height, grid.width) / f >= grid.lattice.tile / 2 and f <= 1 << 16:
        out.append(f)
        f *= 2
    return out


def write_geotiff(
    path: str | Path,
    grid: RasterGrid,
    blocks: Iterable[tuple[tuple[int, int, int, int], np.ndarray]],
    crs: str,
    *,
    overwrite: bool = False,
    progress: Callable[[int], None] | None = None,
    tags: dict[str, str] | None = None,
) -> Path:
    """Write ``blocks`` (``((row_off, col_off, h, w), float32)``, covering ``grid``) to ``path``,
    whole (under a temporary name, then renamed: sss_canonical_ros.files).

    Refuses an existing file unless ``overwrite``, and then any but a GeoTIFF this package
    wrote (tag ``SOFTWARE`` ``sss_canonical_ros ...``, which ``tags`` should say);
    ``progress(pixels)`` after each block.
    """
    import rasterio
    from rasterio.enums import Resampling
    from rasterio.transform import Affine
    from rasterio.windows import Window

    path = Path(path)
    t = grid.lattice.tile
    profile = {
        "driver": "GTiff", "dtype": "float32", "count": 1, "nodata": float("nan"),
        "width": grid.width, "height": grid.height, "crs": parse_crs(crs),
        "transform": Affine(*grid.transform), "tiled": True, "blockxsize": t, "blockysize": t,
        "compress": "deflate", "predictor": 3, "BIGTIFF": "IF_SAFER", "SPARSE_OK": True,
    }
    check_writable_folder(path.resolve().parent, f"the mosaic {path.name}", MosaicError)
    with whole_file(path, GEOTIFF, overwrite, error=MosaicError) as tmp:
        try:
            with rasterio.open(tmp, "w", **profile) as dst:
                for (r, c, h, w), block in blocks:
                    if np.isfinite(block).any():  # an empty block stays sparse: nodata
                        dst.write(block[np.newaxis], window=Window(c, r, w, h))
                    if progress is not None:
                        progress(h * w)
                if tags:
                    dst.update_tags(**tags)
            factors = overview_factors(grid)
            if factors:
                with rasterio.open(tmp, "r+") as dst:
                    dst.build_overviews(factors, Resampling.average)
                    dst.update_tags(ns="rio_overview", resampling="average")
        except rasterio.errors.RasterioIOError as e:
            raise MosaicError(f"cannot write {path}: {e}") from e
    return path


def write_accumulated(path: str | Path, acc: MosaicAccumulator, crs: str, *,
                      overwrite: bool = False, tags: dict[str, str] | None = None
                      ) -> tuple[RasterGrid, int]:
    """Write what ``acc`` holds to ``path`` (:func:`write_geotiff` over its grid, block by
    block); returns the grid and the number of pixels with data."""
    grid = acc.grid()
    filled = 0

    def counted() -> Iterator[tuple[tuple[int, int, int, int], np.ndarray]]:
        nonlocal filled
        for window, block in acc.blocks(grid):
            filled += int(np.count_nonzero(np.isfinite(block)))
            yield window, block

    write_geotiff(path, grid, counted(), crs, overwrite=overwrite, tags=tags)
    return grid, filled
