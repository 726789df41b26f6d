"""Flat-seafloor geometry (docs/spec.md section 1): slant and ground ranges, the canonical grid.

Shapes: ``n`` samples per side, ``m`` canonical bins per side, ``N`` pings. Altitudes ``h`` are
given as ``(N, 1)`` columns so that every per-sample array broadcasts to ``(N, n)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.config import MAX_BINS_PER_SIDE
from sss_canonical_ros.errors import GridError

__all__ = [
    "GroundGrid",
    "SlantGeometry",
    "ground_range",
    "make_ground_grid",
]


def ground_range(slant_range: np.ndarray, altitude: np.ndarray | float) -> np.ndarray:
    """``G(r) = sqrt(max(r^2 - h^2, 0))``: where slant range ``r`` meets a flat floor, m."""
    d = np.square(slant_range) - np.square(altitude)
    np.maximum(d, 0.0, out=d)
    ground: np.ndarray = np.sqrt(d, out=d)
    return ground


@dataclass(frozen=True)
class SlantGeometry:
    """The slant-range layout of one side: ``n`` samples of ``dr`` from ``r0``."""

    n_samples: int
    slant_resolution: float
    first_sample_range: float

    @property
    def edges(self) -> np.ndarray:
        """``(n + 1,)`` slant range of every sample edge, m: ``r0 + j*dr``."""
        return self.first_sample_range + self.slant_resolution * np.arange(
            self.n_samples + 1, dtype=np.float64
        )

    @property
    def centres(self) -> np.ndarray:
        """``(n,)`` slant range of every sample centre, m: ``r0 + (j + 0.5)*dr``."""
        return self.first_sample_range + self.slant_resolution * (
            np.arange(self.n_samples, dtype=np.float64) + 0.5
        )

    @property
    def max_range(self) -> float:
        """Slant range at the far edge of the last sample, m: ``r0 + n*dr``."""
        return self.first_sample_range + self.n_samples * self.slant_resolution


@dataclass(frozen=True)
class GroundGrid:
    """The fixed canonical grid of one side: ``m`` bins of ``resolution`` m from the track.

    Bin ``i`` spans ground range ``[i*dg, (i+1)*dg]``. A canonical row holds the port bins
    ``m-1 .. 0`` and then the starboard bins ``0 .. m-1`` (docs/spec.md section 2).
    """

    n_bins: int
    resolution: float

    @property
    def edges(self) -> np.ndarray:
        """``(m + 1,)`` ground range of every bin edge per side, m."""
        return self.resolution * np.arange(self.n_bins + 1, dtype=np.float64)

    @property
    def centres(self) -> np.ndarray:
        """``(m,)`` ground range of every bin centre per side, m."""
        return self.resolution * (np.arange(self.n_bins, dtype=np.float64) + 0.5)

    @property
    def max_ground_range(self) -> float:
        """Ground range at the far edge of the last bin, m."""
        return self.n_bins * self.resolution

    @property
    def width(self) -> int:
        """Width of a canonical row, ``2m``."""
        return 2 * self.n_bins

    @property
    def display_offsets(self) -> np.ndarray:
        """``(2m,)`` signed across-track position of every bin centre of a canonical row, m.

        Port is negative, starboard positive, in display order (port far first).
        """
        c = self.centres
        return np.concatenate([-c[::-1], c])


def make_ground_grid(ground_resolution: float, max_ground_range: float) -> GroundGrid:
    """The grid of ``m = ceil(max_ground_range / ground_resolution)`` bins per side.

    Every grid is made here, however its range is fixed (``max_ground_range`` or the first
    ping), so this is where the :data:`~sss_canonical_ros.core.config.MAX_BINS_PER_SIDE` limit
    holds: a larger grid raises :class:`~sss_canonical_ros.errors.GridError`.
    """
    ratio = max_ground_range / ground_resolution
    if not ratio <= MAX_BINS_PER_SIDE:  # also NaN and inf
        raise GridError(
            f"{max_ground_range:g} m at ground_resolution {ground_resolution:g} m would be "
            f"{ratio:.0f} bins per side, more than {MAX_BINS_PER_SIDE}"
        )
    # A ratio within round-off of an integer is that integer, so 30 m / 0.05 m gives 600 bins.
    m = math.ceil(ratio - 1e-9 * max(1.0, ratio))
    return GroundGrid(n_bins=max(m, 1), resolution=float(ground_resolution))
