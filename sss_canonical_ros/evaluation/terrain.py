"""How right a canonical survey is over terrain, against a simulated truth (docs/terrain.md).

- :func:`placement_shifts`: per side and per band of ground range, the across-track shift at
  which the canonical rows, placed on the map by their poses (docs/spec.md section 6.1),
  correlate best with the true reflectivity. 0 is right; the flat model's misplacement on a
  slope shows as the shift that undoes it.
- :func:`band_evenness`: the coefficient of variation of the mean canonical value over bands of
  ground range (both sides): a uniform seafloor should come out even.
- :func:`flat_misplacement`: where the flat model puts each sample (``sqrt(r^2 - h^2)``) against
  where it lies on the terrain (the traced ground range), per band: the flat model's error.

Both take plain arrays: canonical rows ``(N, 2m)`` in display order, the grid's
``display_offsets`` ``(2m,)`` (m, port negative), and for the placement the pings' world
positions and headings and a truth ``reflectivity(east, north)``.

>>> offsets = (np.arange(-40, 40) + 0.5) * 0.1               # 4 m a side, 0.1 m bins
>>> rows = np.ones((20, 80)); rows[:, 60:] = 1.5               # starboard past 2 m: brighter
>>> round(band_evenness(rows, offsets, band=2.0), 3)           # 4 bands: 1, 1, 1, 1.5
0.192
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from sss_canonical_ros.core.pose import column_world_positions

__all__ = ["BandShift", "band_evenness", "flat_misplacement", "placement_shifts"]

FloatArray = npt.NDArray[np.float64]


class BandShift(NamedTuple):
    """One side's band of ground range ``[near, far)`` m: the shift (m, outward positive) at
    which the canonical values meet the truth best, that peak correlation, and the pairs."""

    side: str
    near: float
    far: float
    shift: float
    correlation: float
    pairs: int


def _ranks(a: FloatArray) -> FloatArray:
    """Ranks of ``a`` (NaN stays NaN)."""
    out = np.full(a.shape, np.nan)
    ok = np.isfinite(a)
    order = np.argsort(a[ok], kind="stable")
    ranks = np.empty(order.shape[0])
    ranks[order] = np.arange(order.shape[0])
    out[ok] = ranks
    return out


def _correlation(a: FloatArray, b: FloatArray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 10:
        return math.nan
    a, b = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    denom = math.sqrt(float((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / denom) if denom > 0 else math.nan


def placement_shifts(
    rows: FloatArray, offsets: FloatArray, east: FloatArray, north: FloatArray,
    heading_deg: FloatArray, reflectivity: Callable[[FloatArray, FloatArray], FloatArray], *,
    band: float = 7.0, max_shift: float = 4.0,
) -> list[BandShift]:
    """Per side and band, the outward shift ``s`` (a whole number of bins, refined between
    them by a parabola through the peak) maximising the correlation of the canonical value's
    rank at ground range ``g`` with the truth at ``g + s``: the canonical row shows at ``g``
    what lies at ``g + s``. Bands without enough data are left out.

    ``rows`` ``(N, 2m)``; ``offsets`` ``(2m,)`` evenly spaced bin centres; ``east``,
    ``north``, ``heading_deg`` ``(N,)`` the pings' poses; ``reflectivity(east, north)``.
    """
    rows = np.asarray(rows, dtype=np.float64)
    m = offsets.shape[0] // 2
    dg = float(offsets[m + 1] - offsets[m])
    k_max = int(round(max_shift / dg))
    # The truth on the bins' own lattice, from the track out to k_max bins past the grid.
    lattice = (np.arange(m + k_max) + 0.5) * dg
    out: list[BandShift] = []
    for side, sign, values in (("port", -1.0, rows[:, :m][:, ::-1]), ("starboard", 1.0,
                                                                      rows[:, m:])):
        e, n = column_world_positions(east, north, heading_deg, sign * lattice)
        truth = reflectivity(e, n)  # (N, m + k_max)
        for near in np.arange(0.0, m * dg, band):
            far = near + band
            bins = np.flatnonzero((lattice[:m] >= near) & (lattice[:m] < far))
            if bins.size < 5 or np.isfinite(values[:, bins]).sum() < 200:
                continue
            shifts = np.arange(-min(k_max, int(bins[0])), k_max + 1)
            # The canonical values by rank: a law's few huge values near grazing incidence
            # would rule a linear correlation; the truth (a reflectivity map) has none.
            ranked = _ranks(values[:, bins].ravel())
            corr = np.array([_correlation(ranked, truth[:, bins + k].ravel()) for k in shifts])
            if not np.isfinite(corr).any():
                continue
            i = int(np.nanargmax(corr))
            best = float(shifts[i])
            if 0 < i < len(corr) - 1 and np.isfinite(corr[i - 1:i + 2]).all():
                c0, c1, c2 = corr[i - 1], corr[i], corr[i + 1]
                curve = c0 - 2 * c1 + c2
                if curve < 0:
                    best += 0.5 * (c0 - c2) / curve
            pairs = int(np.isfinite(values[:, bins]).sum())
            out.append(BandShift(side, float(near), float(far), best * dg, float(corr[i]),
                                 pairs))
    return out


def band_evenness(rows: FloatArray, offsets: FloatArray, *, band: float = 2.0,
                  min_values: int = 50) -> float:
    """Coefficient of variation (std / mean) of the mean canonical value in every band of
    ground range ``[k band, (k + 1) band)``, each side's bands apart; NaN ignored, bands with
    fewer than ``min_values`` values left out."""
    rows = np.asarray(rows, dtype=np.float64)
    ground = np.abs(np.asarray(offsets, dtype=np.float64))
    means = []
    for side in (offsets < 0, offsets > 0):
        which = np.floor(ground[side] / band).astype(np.intp)
        values = rows[:, side]
        for k in np.unique(which):
            v = values[:, which == k]
            v = v[np.isfinite(v)]
            if v.size >= min_values:
                means.append(float(v.mean()))
    if len(means) < 2:
        return math.nan
    means_a = np.array(means)
    return float(means_a.std() / means_a.mean())


def flat_misplacement(ground: FloatArray, slant_centres: FloatArray, altitude: float, *,
                      band: float = 7.0) -> list[BandShift]:
    """Per side and band of the flat model's ground range, the mean of (where each sample lies
    - where the flat model puts it), m: positive, it lies farther out. ``ground`` ``(2, n)``
    is the traced ground range of every sample (NaN: none; core.terrain_transform's
    SampleGeometry), ``slant_centres`` ``(n,)``, ``altitude`` the flat model's (m); the
    correlation field holds the largest absolute difference in the band."""
    r = np.asarray(slant_centres, dtype=np.float64)
    flat = np.sqrt(np.maximum(r * r - altitude * altitude, 0.0))
    out: list[BandShift] = []
    for side, name in ((0, "port"), (1, "starboard")):
        error = np.asarray(ground[side], dtype=np.float64) - flat
        for near in np.arange(0.0, float(np.nanmax(flat)), band):
            sel = (flat >= near) & (flat < near + band) & np.isfinite(error)
            if sel.sum() < 5:
                continue
            out.append(BandShift(name, float(near), float(near + band),
                                 float(error[sel].mean()), float(np.abs(error[sel]).max()),
                                 int(sel.sum())))
    return out
