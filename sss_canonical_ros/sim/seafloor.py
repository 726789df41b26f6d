"""The simulated seafloor: a multi-scale reflectivity texture with bright, raised blocks.

The map is a grid of ``(rows, cols)`` cells: row ``p`` is the along-track position of ping
``p`` (``p * ping_spacing``), column ``c`` spans across-track ``[y0 + c*dy, y0 + (c+1)*dy]``
(``y`` positive to starboard of the lines' heading). ``reflectivity`` is the seafloor's
backscatter strength in (0, 1]; ``height`` the height of the blocks above the flat floor (m),
which casts the acoustic shadows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TEXTURE_SCALES", "Seafloor", "make_seafloor"]

#: Correlation lengths of the texture's components, m (sand grain, ripples, patches, regions).
TEXTURE_SCALES: tuple[float, ...] = (0.2, 0.8, 3.0, 12.0)
_MEAN_REFLECTIVITY = 0.3
_TEXTURE_CONTRAST = 0.45  # std of log reflectivity
_BLOCK_REFLECTIVITY = (0.8, 1.0)
_BLOCK_HEIGHT = (0.3, 1.5)  # m
_BLOCK_SIZE = (0.8, 4.0)  # m, each side


@dataclass(frozen=True)
class Seafloor:
    """Reflectivity and block heights on one grid (see the module docstring)."""

    reflectivity: np.ndarray
    """``(rows, cols)`` float32 in (0, 1]."""
    height: np.ndarray
    """``(rows, cols)`` float32, m above the flat floor (0 off the blocks)."""
    along_resolution: float
    """m per row (the ping spacing)."""
    across_resolution: float
    """m per column."""
    y_origin: float
    """Across-track position of column 0's left edge, m."""

    def column_of(self, y: float) -> int:
        """The column whose left edge is at ``y`` (``y`` on the grid), for a line's track."""
        return int(round((y - self.y_origin) / self.across_resolution))

    def y_at(self, column: np.ndarray) -> np.ndarray:
        """Across-track position of fractional ``column`` positions (cell edges at integers), m."""
        return self.y_origin + np.asarray(column, dtype=np.float64) * self.across_resolution


def _texture(shape: tuple[int, int], dx: float, dy: float, rng: np.random.Generator) -> np.ndarray:
    """Zero-mean, unit-variance sum of Gaussian-filtered white noise at every TEXTURE_SCALES."""
    noise = rng.standard_normal(shape)
    spectrum = np.fft.rfft2(noise)
    kx = np.fft.fftfreq(shape[0], d=dx)[:, np.newaxis]  # cycles per m
    ky = np.fft.rfftfreq(shape[1], d=dy)[np.newaxis, :]
    k2 = kx * kx + ky * ky
    gain = np.zeros(k2.shape)
    for scale in TEXTURE_SCALES:
        g = np.exp(-2.0 * (np.pi * scale) ** 2 * k2)  # Gaussian of std `scale` m
        # Each scale gets equal variance, so fine grain and large patches are both visible.
        gain += g / np.sqrt(np.mean(g * g))
    field = np.fft.irfft2(spectrum * gain, s=shape)
    field -= field.mean()
    std = field.std()
    return field / std if std > 0 else field


def make_seafloor(
    rows: int,
    y_min: float,
    y_max: float,
    along_resolution: float,
    across_resolution: float,
    n_blocks: int,
    rng: np.random.Generator,
) -> Seafloor:
    """A seafloor of ``rows`` rows covering across-track ``[y_min, y_max]`` (m)."""
    cols = int(np.ceil((y_max - y_min) / across_resolution)) + 1
    field = _texture((rows, cols), along_resolution, across_resolution, rng)
    # Log-normal reflectivity: positive, with the long bright tail real seafloors have.
    sigma = _TEXTURE_CONTRAST
    refl = _MEAN_REFLECTIVITY * np.exp(sigma * field - 0.5 * sigma * sigma)
    height = np.zeros((rows, cols), dtype=np.float32)
    length_m = rows * along_resolution
    width_m = cols * across_resolution
    for _ in range(n_blocks):
        along, across = rng.uniform(*_BLOCK_SIZE, size=2)
        x0 = rng.uniform(0.0, max(length_m - along, 0.0))
        y0 = rng.uniform(0.0, max(width_m - across, 0.0))
        r0, r1 = int(x0 / along_resolution), int(np.ceil((x0 + along) / along_resolution))
        c0, c1 = int(y0 / across_resolution), int(np.ceil((y0 + across) / across_resolution))
        refl[r0:r1, c0:c1] = rng.uniform(*_BLOCK_REFLECTIVITY)
        height[r0:r1, c0:c1] = rng.uniform(*_BLOCK_HEIGHT)
    refl = np.clip(refl, 0.01, 1.0).astype(np.float32)
    return Seafloor(refl, height, along_resolution, across_resolution, float(y_min))
