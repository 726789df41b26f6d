"""A PNG preview of a mosaic GeoTIFF: grey levels, a scale bar and a north arrow (matplotlib).

The GeoTIFF is read decimated to at most ``max_pixels`` on its longer side (GDAL picks the
overview level, so a 10^9-pixel mosaic costs a few MB), scaled between its 2nd and 98th
percentiles, NaN drawn in a pale blue-grey. Axes are eastings and northings in metres; the scale
bar is a round length near a fifth of the width.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sss_canonical_ros.files import PNG, PNG_SOFTWARE, write_whole
from sss_canonical_ros.mosaic.grid import MosaicError

__all__ = ["nice_length", "write_preview"]


def nice_length(span: float) -> float:
    """A round length (1, 2 or 5 x 10^k m) close to a fifth of ``span``.

    >>> nice_length(1000.0), nice_length(37.0)
    (200.0, 5.0)
    """
    target = max(span / 5.0, 1e-9)
    k = 10.0 ** math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * k <= target:
            return m * k
    return k


def write_preview(tif: str | Path, png: str | Path, *, max_pixels: int = 1600,
                  title: str | None = None, overwrite: bool = False) -> Path:
    """Draw ``tif`` into ``png`` (module docstring), whole, refusing an existing file unless
    ``overwrite`` (and then any but a PNG this package wrote); returns the PNG's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import rasterio
    from matplotlib.patches import Rectangle

    with rasterio.open(tif) as src:
        scale = max(1.0, max(src.width, src.height) / max_pixels)
        shape = (max(1, round(src.height / scale)), max(1, round(src.width / scale)))
        image = src.read(1, out_shape=shape, masked=False).astype(np.float64)
        west, south, east, north = src.bounds
        crs = src.crs.to_string() if src.crs else "no CRS"
    finite = np.isfinite(image)
    lo, hi = (np.percentile(image[finite], (2, 98)) if finite.any() else (0.0, 1.0))
    hi = hi if hi > lo else lo + 1.0
    fig, ax = plt.subplots(figsize=(8, 8 * max(0.3, min(3.0, shape[0] / shape[1]))), dpi=120)
    ax.set_facecolor("#c8d0d8")
    ax.imshow(np.where(finite, image, np.nan), cmap="gray", vmin=lo, vmax=hi,
              extent=(west, east, south, north), interpolation="nearest")
    width, height = east - west, north - south
    bar = nice_length(width)
    x0, y0 = west + 0.05 * width, south + 0.05 * height
    ax.add_patch(Rectangle((x0, y0), bar, 0.012 * height, color="black"))
    ax.text(x0 + bar / 2, y0 + 0.02 * height, f"{bar:g} m", ha="center", va="bottom",
            fontsize=9, color="black",
            bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none"})
    ax.annotate("N", xy=(0.93, 0.95), xytext=(0.93, 0.83), xycoords="axes fraction",
                ha="center", va="center", fontsize=12, fontweight="bold",
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 2})
    ax.set_xlabel(f"easting, m ({crs})")
    ax.set_ylabel("northing, m")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.tick_params(labelsize=7)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    try:
        # The Software text chunk is how a later --overwrite knows the file as the package's.
        return write_whole(png, lambda f: fig.savefig(f, format="png",
                                                      metadata={"Software": PNG_SOFTWARE}),
                           PNG, overwrite, error=MosaicError)
    finally:
        plt.close(fig)
