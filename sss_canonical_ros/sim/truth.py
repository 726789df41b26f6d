"""Ground-truth correspondences between survey lines, from the simulator's known geometry.

A keypoint is a point of the seafloor: along-track ping ``p`` (every line pings at the same
along-track positions) and across-track position ``y`` (m, positive to starboard). In a line at
across-track offset ``y_L`` and altitude ``h_p`` it lies at ground range ``g = |y - y_L|``, on
starboard when ``y > y_L``:

- raw: slant range ``r = sqrt(g^2 + h_p^2)``, sample ``u = (r - r0) / dr - 0.5`` (centre of
  sample ``j`` at ``u = j``), display column ``n + u`` (starboard) or ``n - 1 - u`` (port);
- canonical: bin ``v = g / dg - 0.5``, display column ``m + v`` or ``m - 1 - v``.

Columns are fractional, with pixel centres at integers; rows are the ping index.

World positions (:func:`bin_world_positions`): the seafloor under canonical bin ``v`` of ping
``p`` of a line is the point ``x = p * ping_spacing`` along the lines, ``y = y_L +/- (v + 0.5)
dg`` across (starboard +), taken into the world by the survey's heading and origin
(``sim.options.survey_to_world``), independently of the pose and of the core's mapping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.sim.options import SurveyOptions, survey_to_world

__all__ = [
    "KeypointSet",
    "bin_world_positions",
    "canonical_columns",
    "choose_keypoint_sets",
    "raw_columns",
    "side_of",
]


@dataclass(frozen=True)
class KeypointSet:
    """``K`` seafloor points seen by lines ``line1`` and ``line2``: one patch pair."""

    name: str
    line1: int
    line2: int
    pings: np.ndarray
    """``(K,)`` int, along-track ping index."""
    y: np.ndarray
    """``(K,)`` float, across-track position, m."""


def side_of(y: np.ndarray, line_offset: float) -> int:
    """1 (starboard) when every ``y`` is to starboard of the line, 0 (port) when none is."""
    starboard = np.asarray(y) > line_offset
    if starboard.all():
        return 1
    if not starboard.any():
        return 0
    raise ValueError("a keypoint set straddles the line's track")


def raw_columns(
    y: np.ndarray,
    line_offset: float,
    altitude: np.ndarray,
    n_samples: int,
    slant_resolution: float,
    first_sample_range: float = 0.0,
) -> np.ndarray:
    """``(K,)`` display columns of raw samples seeing ``y`` from altitude ``altitude`` ``(K,)``."""
    offset = np.asarray(y, dtype=np.float64) - line_offset
    r = np.hypot(offset, altitude)
    u = (r - first_sample_range) / slant_resolution - 0.5
    return np.where(offset > 0, n_samples + u, n_samples - 1 - u)


def canonical_columns(
    y: np.ndarray, line_offset: float, n_bins: int, ground_resolution: float
) -> np.ndarray:
    """``(K,)`` display columns of the canonical bins holding ``y`` (``n_bins`` per side)."""
    offset = np.asarray(y, dtype=np.float64) - line_offset
    v = np.abs(offset) / ground_resolution - 0.5
    return np.where(offset > 0, n_bins + v, n_bins - 1 - v)


def bin_world_positions(
    options: SurveyOptions, line_offset: float, n_bins: int, ground_resolution: float,
    pings: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World ``(east, north)`` of every canonical bin centre of a line, ``(P, 2 n_bins)`` each
    in display order (port far first), for ``pings`` (default: all), m."""
    p = np.arange(options.pings) if pings is None else np.asarray(pings)
    v = np.arange(n_bins, dtype=np.float64)
    g = (v + 0.5) * ground_resolution
    across = np.concatenate([line_offset - g[::-1], line_offset + g])  # display order
    x = (p * options.ping_spacing)[:, np.newaxis]
    return survey_to_world(options, np.broadcast_to(x, (p.size, across.size)),
                           np.broadcast_to(across, (p.size, across.size)))


def _valid_intervals(offset: float, g_lo: float, g_hi: float) -> list[tuple[float, float]]:
    if g_hi <= g_lo:
        return []
    return [(offset - g_hi, offset - g_lo), (offset + g_lo, offset + g_hi)]


def _intersect(a: list[tuple[float, float]], b: list[tuple[float, float]]):
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if hi > lo:
                out.append((lo, hi))
    return out


def choose_keypoint_sets(
    options: SurveyOptions, altitudes: list[np.ndarray], rng: np.random.Generator
) -> list[KeypointSet]:
    """Keypoint sets for every pair of lines, every ``2 * set_pings`` pings along the track.

    A set lies where both lines see the seafloor outside the nadir zone (incidence above
    ``nadir_angle_deg + 5``) and inside their range, with room for the patch margin.
    """
    offsets = options.line_offsets
    n_pings, span, width = options.pings, options.set_pings, options.set_width
    edge = options.pair_margin
    pad = 1.5 * options.pair_margin * max(options.ground_resolution, options.slant_resolution)
    tan_nadir = math.tan(math.radians(options.nadir_angle_deg + 5.0))
    sets: list[KeypointSet] = []
    for a in range(options.lines):
        for b in range(a + 1, options.lines):
            for p0 in range(edge, n_pings - span - edge + 1, 2 * span):
                window = slice(p0, p0 + span)
                ranges = []
                for line in (a, b):
                    h = float(np.max(altitudes[line][window]))
                    g_lo = h * tan_nadir + pad
                    g_hi = math.sqrt(options.slant_range**2 - h * h) - pad
                    ranges.append(_valid_intervals(offsets[line], g_lo, g_hi))
                for lo, hi in _intersect(*ranges):
                    if hi - lo < width:
                        continue
                    centre = rng.uniform(lo + width / 2, hi - width / 2)
                    k = options.keypoints_per_set
                    pings = np.sort(rng.integers(p0, p0 + span, size=k))
                    y = rng.uniform(centre - width / 2, centre + width / 2, size=k)
                    s1 = side_of(y, offsets[a])
                    s2 = side_of(y, offsets[b])
                    name = f"l{a}-l{b}_p{p0:05d}_{'ps'[s1]}{'ps'[s2]}"
                    sets.append(KeypointSet(name, a, b, pings, y))
    return sets
