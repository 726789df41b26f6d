"""The forward model of one survey line: reflectivity x beam pattern x Lambertian law x speckle.

Per side and ping, the seafloor under the line is a step function of ground range ``g`` (one
map cell per step). A raw sample's expected intensity is the mean of the visible reflectivity
over its ground footprint ``[G(r_j), G(r_{j+1})]`` (the exact integral of the step function,
from running sums), times the two-way beam pattern ``B`` and the Lambertian law ``L`` at the
sample's centre: exactly the model the canonical transform divides out, through the same core
functions. A time-varied gain is taken as perfect (no spreading loss). Then comes speckle
(Gamma, mean 1), an additive noise floor, and quantisation to the raw encoding.

Shapes: ``N`` pings, ``n`` samples per side, ``C`` map cells per side.
"""

from __future__ import annotations

import math

import numpy as np

from sss_canonical_ros.core.geometry import SlantGeometry, ground_range
from sss_canonical_ros.core.intensity import beam_k, beam_pattern, lambertian
from sss_canonical_ros.core.transform import sides_to_display
from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.seafloor import Seafloor

__all__ = [
    "NOISE_FLOOR",
    "PEAK_LEVEL",
    "footprint_means",
    "intensity_gain",
    "quantise_intensity",
    "side_cells",
    "simulate_line",
    "visible",
]

#: Mean of the additive noise floor, as a fraction of full scale (the water column's level).
NOISE_FLOOR = 0.0005
#: Expected level of reflectivity 1 where the beam pattern times the law peaks, of full scale.
PEAK_LEVEL = 0.35
_PINGS_PER_CHUNK = 256


def side_cells(
    seafloor: Seafloor, column: int, side: int, n_cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(N, C)`` reflectivity and height from a line's track outwards; side 0 port, 1 starboard.

    Cell ``c`` spans ground range ``[c*dy, (c+1)*dy]`` from the track at map column ``column``.
    """
    if side == 1:
        cols = slice(column, column + n_cells)
        return seafloor.reflectivity[:, cols], seafloor.height[:, cols]
    lo = column - n_cells
    if lo < 0:
        raise ValueError(f"the map ends {-lo} cells short of the port swath")
    cols = slice(column - 1, lo - 1 if lo > 0 else None, -1)
    return seafloor.reflectivity[:, cols], seafloor.height[:, cols]


def visible(height: np.ndarray, altitude: np.ndarray, resolution: float) -> np.ndarray:
    """``(N, C)`` bool: cells the transducer at ``altitude`` ``(N, 1)`` sees (not in a shadow).

    A cell is lit when the ray to it rises at least as steeply as the ray to any nearer cell:
    the slope ``(z - h) / g`` must not fall below its running maximum.
    """
    centres = resolution * (np.arange(height.shape[-1], dtype=np.float64) + 0.5)
    slope = (height - altitude) / centres
    return slope >= np.maximum.accumulate(slope, axis=-1) - 1e-12


def footprint_means(values: np.ndarray, resolution: float, ground_edges: np.ndarray) -> np.ndarray:
    """Mean of the step function ``values`` ``(N, C)`` over ``[g_j, g_{j+1}]``: ``(N, n)``.

    ``ground_edges`` is ``(N, n + 1)``, non-decreasing; a zero-length footprint (water column)
    gives 0. Beyond the last cell the step function is 0.
    """
    n_cells = values.shape[-1]
    running = np.zeros(values.shape[:-1] + (n_cells + 1,))
    np.cumsum(values * resolution, axis=-1, out=running[..., 1:])
    cell = np.clip(np.floor(ground_edges / resolution).astype(np.intp), 0, n_cells - 1)
    inside = np.clip(ground_edges - cell * resolution, 0.0, resolution)
    integral = np.take_along_axis(running, cell, axis=-1) + inside * np.take_along_axis(
        values, cell, axis=-1
    )
    length = np.diff(ground_edges, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.diff(integral, axis=-1) / np.where(length > 0, length, 1.0)
    return np.where(length > 0, mean, 0.0)


def _angle_factor(
    centres: np.ndarray, altitude: np.ndarray, options: SurveyOptions, k: float,
    roll: np.ndarray | None = None, side: int = 0,
) -> np.ndarray:
    """``(N, n)`` ``B * L`` at the sample centres, 0 in the water column.

    ``roll`` ``(N, 1)`` degrees tilts the beam axis of ``side`` (0 port: depression - roll,
    1 starboard: + roll; docs/spec.md section 6.1); None is level.
    """
    h = altitude
    seafloor = centres > h
    r = np.where(seafloor, centres, 2.0 * h)  # any slant range beyond h: masked below
    cos_t = h / r
    sin_t = ground_range(r, h) / r
    if roll is None:
        b = beam_pattern(cos_t, sin_t, options.depression_deg, k)
    else:
        phi0 = np.radians(options.depression_deg + (roll if side == 1 else -roll))
        x = k * (cos_t * np.cos(phi0) - sin_t * np.sin(phi0))
        with np.errstate(divide="ignore", invalid="ignore"):
            b = np.where(x == 0, 1.0, (np.sin(x) / np.where(x == 0, 1.0, x)) ** 4)
    factor = b * lambertian(cos_t, sin_t, options.law)
    return np.where(seafloor, factor, 0.0)


def intensity_gain(options: SurveyOptions) -> float:
    """Gain putting reflectivity 1 at ``PEAK_LEVEL`` where ``B * L`` peaks (incidence >= 20 deg).

    Taken at the lowest line's base altitude, so a survey's lines share one gain.
    """
    h = np.array([[min(options.line_altitudes)]])
    slant = SlantGeometry(options.samples, options.slant_resolution, 0.0)
    centres = slant.centres[np.newaxis, :]
    factor = _angle_factor(centres, h, options, beam_k(options.beam_width_deg))
    steep = centres < h / math.cos(math.radians(20.0))
    peak = float(np.max(np.where(steep, 0.0, factor)))
    return PEAK_LEVEL / peak if peak > 0 else 1.0


def quantise_intensity(intensity: np.ndarray, options: SurveyOptions) -> np.ndarray:
    """Fractions of full scale -> the encoding's samples (integers saturate at full scale)."""
    dtype = options.sample_dtype
    if dtype.kind == "f":
        return intensity.astype(dtype)
    full = options.full_scale
    return np.clip(np.rint(intensity * full), 0, full).astype(dtype)


def simulate_line(
    seafloor: Seafloor,
    column: int,
    altitudes: np.ndarray,
    options: SurveyOptions,
    rng: np.random.Generator,
    rolls_deg: np.ndarray | None = None,
) -> np.ndarray:
    """Raw display rows ``(N, 2n)`` of the line whose track is at map ``column``.

    ``altitudes`` is ``(N,)`` m, ``rolls_deg`` ``(N,)`` degrees (None: level); the result has
    the encoding's sample type.
    """
    n = options.samples
    slant = SlantGeometry(n, options.slant_resolution, 0.0)
    k = beam_k(options.beam_width_deg)
    gain = intensity_gain(options)
    res = seafloor.across_resolution
    n_cells = int(math.ceil(options.slant_range / res)) + 1
    n_pings = altitudes.shape[0]
    out = np.empty((n_pings, 2 * n), dtype=options.sample_dtype)
    edges, centres = slant.edges, slant.centres
    looks = options.speckle_looks
    for lo in range(0, n_pings, _PINGS_PER_CHUNK):
        hi = min(lo + _PINGS_PER_CHUNK, n_pings)
        h = altitudes[lo:hi, np.newaxis].astype(np.float64)
        ground_edges = ground_range(edges, h)  # (N, n + 1)
        roll = None if rolls_deg is None else rolls_deg[lo:hi, np.newaxis].astype(np.float64)
        level = gain * _angle_factor(centres, h, options, k) if roll is None else None
        sides = np.empty((hi - lo, 2, n))
        for side in (0, 1):
            refl, height = side_cells(seafloor, column, side, n_cells)
            lit = refl[lo:hi] * visible(height[lo:hi], h, res)
            factor = level if level is not None else gain * _angle_factor(
                centres, h, options, k, roll, side)  # (N, n)
            sides[:, side] = footprint_means(lit, res, ground_edges) * factor
        if looks > 0:
            sides *= rng.gamma(looks, 1.0 / looks, size=sides.shape)
        sides += rng.exponential(NOISE_FLOOR, size=sides.shape)
        out[lo:hi] = quantise_intensity(sides_to_display(sides), options)
    return out
