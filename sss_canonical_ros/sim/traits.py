"""Give a real or simulated survey the traits of other sonars, with the truth kept.

Real first returns come in two kinds (docs/real-sonars.md): a narrow sidescan beam tilted down
sees nothing at nadir, so the seafloor echo ramps up from where the beam's lower edge meets the
floor (the repository's Marine Sonic file: from 1.15 h); a wide beam sees nadir, where the
floor returns a sharp specular spike at exactly 1.00 h (a Reson SeaBat: 6 times the far-range
level). These functions turn display rows ``(N, 2n)`` (float, linear echo level) recorded at
known altitudes into rows with such traits, so a test or a benchmark knows the altitude the
sonar should find:

- :func:`nadir_echo`: the floor seen from nadir out: the gap between ``h`` and the beam edge
  filled with the floor's level, and a specular spike at ``h``;
- :func:`water_column_target`: a long bright target in the water column on one side (a fish
  school, a tow cable's wake, a thermocline), the thing a first-return tracker must not take;
- :func:`downsample`, :func:`quantise`: fewer samples, 1- or 2-byte samples.

>>> import numpy as np
>>> rows = np.full((2, 200), 10.0)
>>> rows[:, :60] = rows[:, 140:] = 1000.0      # the floor from sample 40 out on both sides
>>> out = nadir_echo(rows, np.array([2.0, 2.0]), slant_resolution=0.05, seed=0)
>>> bool(out[0, 100 + 40] > 3000)   # starboard sample 40 (r = 2.0 m) holds the spike
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["downsample", "nadir_echo", "quantise", "water_column_target"]


def _ranges(n: int, dr: float) -> np.ndarray:
    return (np.arange(n) + 0.5) * dr


def _sides(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = rows.shape[1] // 2
    return rows[:, :n][:, ::-1], rows[:, n:]  # views, near to far


def nadir_echo(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float, *,
               spike_ratio: float = 6.0, spike_width: float = 0.03, edge: float = 1.2,
               seed: int = 0) -> np.ndarray:
    """Float copy of ``rows`` as a wide beam would see the floor: from ``h`` to
    ``edge * h`` the floor's level (the median over 1.3 h to 2 h) with speckle, and over
    ``h`` to ``(1 + spike_width) h`` a specular spike of ``spike_ratio`` times that level."""
    rng = np.random.default_rng(seed)
    out = np.array(rows, dtype=np.float64)
    n = out.shape[1] // 2
    r = _ranges(n, slant_resolution)
    for side in _sides(out):
        for x, h in zip(side, altitudes, strict=True):
            if not np.isfinite(h):
                continue
            far = (r >= 1.3 * h) & (r <= 2.0 * h)
            level = float(np.median(x[far])) if far.any() else float(np.median(x))
            gap = (r >= h) & (r < edge * h)
            x[gap] = level * rng.gamma(4.0, 0.25, size=int(gap.sum()))
            spike = (r >= h) & (r <= (1.0 + spike_width) * h)
            x[spike] = spike_ratio * level * rng.gamma(8.0, 1.0 / 8.0, size=int(spike.sum()))
    return out


def water_column_target(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float,
                        pings: slice, *, side: int = 0, start: float = 0.45,
                        stop: float = 0.75, level_ratio: float = 1.0,
                        seed: int = 1) -> np.ndarray:
    """Float copy of ``rows`` with a bright target from ``start * h`` to ``stop * h`` in the
    water column of ``side`` (0 port, 1 starboard) over ``pings``, at ``level_ratio`` times
    the floor's median level."""
    rng = np.random.default_rng(seed)
    out = np.array(rows, dtype=np.float64)
    n = out.shape[1] // 2
    r = _ranges(n, slant_resolution)
    target_side = _sides(out)[side]
    for i in range(*pings.indices(out.shape[0])):
        h = altitudes[i]
        x = target_side[i]
        level = float(np.median(x[(r >= 1.3 * h) & (r <= 2.0 * h)]))
        band = (r >= start * h) & (r <= stop * h)
        x[band] = level_ratio * level * rng.gamma(4.0, 0.25, size=int(band.sum()))
    return out


def downsample(rows: np.ndarray, factor: int) -> np.ndarray:
    """Mean of ``factor`` neighbouring samples per side: ``(N, 2n)`` -> ``(N, 2n/factor)``."""
    rows = np.asarray(rows, dtype=np.float64)
    n = rows.shape[1] // 2
    m = n // factor
    port, starboard = _sides(rows)
    near = [s[:, : m * factor].reshape(len(rows), m, factor).mean(axis=2)
            for s in (port, starboard)]
    return np.concatenate([near[0][:, ::-1], near[1]], axis=1)


def quantise(rows: np.ndarray, dtype: str, full_scale_quantile: float = 99.9) -> np.ndarray:
    """Rows scaled so the ``full_scale_quantile`` % sample is full scale, as ``dtype``
    integers (``u1`` or ``<u2``; saturating, as a recorder does)."""
    rows = np.asarray(rows, dtype=np.float64)
    full = float(np.iinfo(np.dtype(dtype)).max)
    top = float(np.percentile(rows, full_scale_quantile)) or 1.0
    return np.clip(np.rint(rows * (full / top)), 0, full).astype(dtype)
