"""What a mosaic is asked for, once for ``sss-canonical mosaic`` and ``batch --mosaic``, and its
checks, made before anything is read (docs/spec.md section 6.2).

>>> o = MosaicOptions("m.tif", 0.25)
>>> o.blend.value, o.max_gap, o.max_memory
('weighted', 5.0, 256.0)
>>> MosaicOptions("m.tif", -1.0).check()
Traceback (most recent call last):
...
sss_canonical_ros.mosaic.grid.MosaicError: --resolution must be a positive number ... got -1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from sss_canonical_ros.files import GEOTIFF, PNG, check_output, check_writable_folder
from sss_canonical_ros.mosaic.accumulate import DEFAULT_MAX_GAP, Blend
from sss_canonical_ros.mosaic.grid import MosaicError
from sss_canonical_ros.mosaic.writer import parse_crs

__all__ = ["DEFAULT_MAX_MEMORY", "MosaicOptions"]

#: MB of raster tiles held in memory by default; the rest is spooled to disk.
DEFAULT_MAX_MEMORY = 256.0


@dataclass(frozen=True)
class MosaicOptions:
    """A mosaic's options (``sss-canonical mosaic --help``): the GeoTIFF to write, its pixel
    size (m) and CRS (None: the inputs'), the blend, the weight scale (m; None: a quarter of
    the swath half-width), the largest gap joined (m), the memory for tiles (MB), whether
    existing outputs the package wrote may be replaced, and a preview PNG (None: none)."""

    output: str
    resolution: float
    crs: str | None = None
    blend: Blend = Blend.WEIGHTED
    weight_scale: float | None = None
    max_gap: float = DEFAULT_MAX_GAP
    max_memory: float = DEFAULT_MAX_MEMORY
    overwrite: bool = False
    png: str | None = None

    def __post_init__(self) -> None:
        # A name from the command line becomes the enum (a bad one fails as Blend's ValueError).
        object.__setattr__(self, "blend", Blend(self.blend))

    def check(self) -> None:
        """A bad option or output: MosaicError with the reason, before anything runs."""
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MosaicError(f"--resolution must be a positive number of metres, got "
                              f"{self.resolution}")
        if self.crs and parse_crs(self.crs) is None:
            raise MosaicError(f"--crs {self.crs!r} is not a CRS pyproj knows")
        outputs = [(Path(self.output), GEOTIFF, "the mosaic")]
        if self.png is not None:
            outputs.append((Path(self.png), PNG, "--png"))
        for path, fmt, what in outputs:
            check_output(path, self.overwrite, fmt, MosaicError)
            check_writable_folder(path.resolve().parent, f"{what} {path.name}", MosaicError)
