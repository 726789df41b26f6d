"""An independent, brute-force reading of the terrain-aware transform (docs/terrain.md), for the
tests only.

It takes a beam-plane profile (the nodes the transform samples from the DEM) and follows the
text point by point on a fine grid of ground (``step`` m, far below a bin): each point's depth,
slopes and slant range by linear interpolation between the nodes; lit where its depression
tangent does not exceed that of any nearer point; the valid ground from the first lit point
past the nadir cut; usable where, from there on, its slant range is not short of the largest
so far by more than half a sample (first return only, at the sonar's resolution); each usable
point belongs to the slant sample whose range interval holds its range. A sample is corrected
at the usable point its centre's range meets (the ray's depression for the beam, found by
bisection of ``k`` as test/reference.py does, and the incidence on the normal
``(-dz/da, -dz/dg, 1)``), and is dropped when its centre meets no usable point (a shadow), when
it is lit the wrong way or more obliquely than the grazing limit (unless the flat floor would
be), or when its range interval holds the whole of a gap. A bin is the mean of the corrected
samples over its usable points, with the points' ground length as weights. Its cover (the
fraction of the bin's points that count) and how fast the range grows over it let a test
compare only the bins that are whole in both and well-conditioned (on a face square to the ray
a sample's footprint is long, and which of two neighbouring samples holds the ground is a
matter of a fraction of a sample in range).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from reference import k_by_bisection

from sss_canonical_ros.core.terrain import BeamPlaneProfile


class _Ground(NamedTuple):
    """The fine points of one side and what the text says of them."""

    g: np.ndarray
    d: np.ndarray
    ps: np.ndarray  # across-track slope
    pa: np.ndarray  # along-track slope
    r: np.ndarray
    lit: np.ndarray
    usable: np.ndarray
    reach: np.ndarray  # the largest usable range so far
    start: int  # the first point past the nadir cut


def _ground(g_nodes, depth, across, along, *, dr, nadir_angle_deg, step) -> _Ground | None:
    """Every ``step`` m of ground: lit, past the cut, usable (first return)."""
    valid = np.isfinite(depth)
    end = int(np.argmin(valid)) if not valid.all() else valid.size
    g = np.arange(0.0, g_nodes[end - 1] + 0.5 * step, step)
    d = np.interp(g, g_nodes[:end], depth[:end])
    r = np.hypot(g, d)
    with np.errstate(divide="ignore"):
        t = np.where(g > 0, d / np.where(g > 0, g, 1.0), np.inf)
    lit = t <= np.minimum.accumulate(t)
    past = lit & (g >= d * math.tan(math.radians(nadir_angle_deg)))
    if not past.any():
        return None
    start = int(np.argmax(past))
    after = np.arange(g.size) >= start
    # First return, at the sonar's resolution: a lit point is hidden when its range falls short
    # of a nearer lit point's by more than half a sample.
    most = np.maximum.accumulate(np.where(lit & after, r, -np.inf))
    usable = lit & after
    usable[1:] &= r[1:] >= most[:-1] - 0.5 * dr
    reach = np.maximum.accumulate(np.where(usable, r, -np.inf))
    return _Ground(g, d, np.interp(g, g_nodes[:end], across[:end]),
                   np.interp(g, g_nodes[:end], along[:end]), r, lit, usable, reach, start)


def _corrected(samples, p: _Ground, *, dr, r0, law, beam_correction, beam_width_deg,
               depression_deg, altitude, max_incidence_deg, step):
    """Every sample corrected at the usable point its centre's range meets: the values, which
    count, and their incidence (deg)."""
    n = samples.shape[0]
    g, d, r = p.g, p.d, p.r
    centre = r0 + (np.arange(n) + 0.5) * dr
    found = np.searchsorted(p.reach, centre)
    at = np.minimum(found, g.size - 1)
    met = (found < g.size) & p.usable[at] & (r[at] - centre <= 2 * step)
    gj, dj, rj = g[at], d[at], r[at]
    # Before the cut, the centre's point lies on the first valid ground's line extended back
    # (it matters for the sample whose footprint straddles the cut).
    start = p.start
    slope = (d[start + 1] - d[start]) / step if start + 1 < g.size else 0.0
    c0 = d[start] - slope * g[start]
    a = 1.0 + slope * slope
    early = at == start
    met |= early
    g_line = (np.sqrt(np.maximum(a * centre**2 - c0 * c0, 0.0)) - slope * c0) / a
    gj = np.where(early, g_line, gj)
    dj = np.where(early, c0 + slope * g_line, dj)
    rj = np.where(early, centre, rj)
    beam = np.ones(n)
    if beam_correction:
        phi0 = math.radians(depression_deg)
        x = k_by_bisection(beam_width_deg) * (dj / rj * math.cos(phi0) - gj / rj * math.sin(phi0))
        with np.errstate(divide="ignore", invalid="ignore"):
            beam = np.where(x == 0, 1.0, (np.sin(x) / x) ** 4)
    cos_i = (dj + gj * p.ps[at]) / (rj * np.sqrt(1.0 + p.ps[at] ** 2 + p.pa[at] ** 2))
    sin_i = np.sqrt(np.maximum(1.0 - cos_i * cos_i, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = {"none": np.ones(n), "cos": cos_i, "cos2": cos_i * cos_i,
               "cot": cos_i / sin_i}[law]
        corrected = samples / (beam * lam)
    # Lit more obliquely than max_incidence_deg from the normal (or, where the flat floor
    # would be lit nearly so, than 2 deg past it, in cos): a shadow's fringe. (Its point lies
    # up to a step past the centre's range: the flat floor's own incidence must stay lit.)
    limit = np.minimum(math.cos(math.radians(max_incidence_deg)),
                       altitude / centre - math.sin(math.radians(2.0)))
    counted = met & (cos_i > 0) & (cos_i >= limit * (1 - 1e-4)) & (beam * lam > 0)
    counted &= np.isfinite(corrected)
    # A sample whose range interval holds a whole gap (between consecutive usable points): a
    # layover gap (its hidden points lit), or a shadow narrower than a sample.
    idx = np.flatnonzero(p.usable)
    for i in np.flatnonzero(np.diff(idx) > 1):
        near, far = p.reach[idx[i]], r[idx[i + 1]]
        j_lo, j_hi = math.floor((near - r0) / dr), math.floor((far - r0) / dr)
        layover = p.lit[idx[i] + 1:idx[i + 1]].all()
        if (layover or j_lo == j_hi) and 0 <= j_lo < n:
            counted[j_lo] = False
    return corrected, counted, np.degrees(np.arccos(np.clip(cos_i, -1.0, 1.0)))


def _side(samples, g_nodes, depth, across, along, *, dr, r0, dg, m, law, beam_correction,
          beam_width_deg, depression_deg, nadir_angle_deg, g_max, step, altitude,
          max_incidence_deg=80.0):
    p = _ground(g_nodes, depth, across, along, dr=dr, nadir_angle_deg=nadir_angle_deg,
                step=step)
    if p is None:
        return np.full(m, np.nan), np.zeros(m), np.full(m, np.inf), np.zeros(m), np.zeros(m)
    corrected, counted, incidence = _corrected(
        samples, p, dr=dr, r0=r0, law=law, beam_correction=beam_correction,
        beam_width_deg=beam_width_deg, depression_deg=depression_deg, altitude=altitude,
        max_incidence_deg=max_incidence_deg, step=step)
    n = samples.shape[0]
    g, r = p.g, p.r
    sample = np.floor((r - r0) / dr).astype(np.intp)
    keep = p.usable & (sample >= 0) & (sample < n) & (g <= g_max)
    keep[keep] = counted[sample[keep]]
    in_grid = (g >= g[p.start]) & (g < m * dg)
    which = np.floor(g / dg).astype(np.intp)
    total = np.bincount(which[in_grid], minlength=m)[:m]
    mine = in_grid & keep
    count = np.bincount(which[mine], minlength=m)[:m]
    sums = np.bincount(which[mine], weights=corrected[sample[mine]], minlength=m)[:m]
    # How fast the range grows over the ground: near 0 on a face square to the ray, where a
    # sample's footprint is long and which sample holds the ground is ill-conditioned.
    steep = np.full(m, np.inf)
    np.minimum.at(steep, which[in_grid], np.abs(np.gradient(r, step)[in_grid]))
    # The incidences of a bin's counted samples: at grazing (and for cot normal) incidence a
    # law amplifies any difference of the normal.
    grazing, facing = np.zeros(m), np.full(m, 90.0)
    np.maximum.at(grazing, which[mine], incidence[sample[mine]])
    np.minimum.at(facing, which[mine], incidence[sample[mine]])
    with np.errstate(divide="ignore", invalid="ignore"):
        cover = np.where(total > 0, count / np.maximum(total, 1), 0.0)
        bins = np.where(count > 0, sums / np.maximum(count, 1), np.nan)
    return bins, cover, steep, facing, grazing


class Reference(NamedTuple):
    """The brute force's canonical row ``(2m,)``, every bin's cover (the fraction of its ground
    that counts), its smallest ``|dR/dg|`` (how fast the range grows over it) and the smallest
    and largest incidence of its samples (deg)."""

    row: np.ndarray
    cover: np.ndarray
    growth: np.ndarray
    least_incidence: np.ndarray
    most_incidence: np.ndarray


def terrain_reference(row: np.ndarray, profile: BeamPlaneProfile, roll_deg: float = 0.0,
                      step: float = 1e-3, **kw) -> Reference:
    """Display row ``(2n,)`` and its profile -> the :class:`Reference` in display order
    (docs/spec.md section 2). ``kw``: dr, r0, dg, m, law, beam_correction, beam_width_deg,
    depression_deg, nadir_angle_deg, g_max."""
    n = row.shape[0] // 2
    row = row.astype(np.float64)
    nodes = profile.spacing * np.arange(profile.nodes)
    depression = kw.pop("depression_deg")
    port, starboard = (
        _side(samples, nodes, profile.depth[side], profile.across_slope[side],
              profile.along_slope[side], depression_deg=depression + tilt, step=step,
              altitude=profile.altitude, **kw)
        for side, samples, tilt in ((0, row[:n][::-1], -roll_deg), (1, row[n:], roll_deg)))
    return Reference(*(np.concatenate([p[::-1], s]) for p, s in zip(port, starboard,
                                                                      strict=True)))
