"""Terrain in a ping's beam plane, and every slant range traced to where it meets it.

The flat transform (docs/spec.md section 1) puts the seafloor at the altitude ``h`` everywhere.
Here the seafloor is a DEM (core/elevation.py), sampled in the ping's **beam plane**: the
vertical plane across the track through the sonar (a roll turns the transducers about the
forward axis, so it tilts the beams inside this plane and does not move it; pitch and lever
arms are taken as zero). Per side, near to far:

- **Profile.** Nodes at horizontal ground range ``g_k = k * spacing`` from the nadir along the
  side's across-track direction (starboard ``(cos psi, -sin psi)`` in (east, north), port its
  opposite: the world position of docs/spec.md section 6.1). Each node holds its **depth** below
  the sonar ``d = h + (z_nadir - z)`` (``h`` the sonar's height above the terrain at nadir) and
  the terrain's slopes: across track ``dz/dg`` (rising away from the track positive) and along
  track ``dz/da``, central differences over two nodes (two spacings) each way, which is the
  bilinear interpolation of the DEM's own central differences when the spacing is half a cell.
  Between nodes the terrain is linear. Holes of at most ``max_hole`` nodes are bridged
  linearly; the profile ends at the first longer hole or at the DEM's edge.
- **Visibility (acoustic shadow).** A node is lit when the ray to it is no steeper than the ray
  to any nearer node: its depression tangent ``d / g`` does not exceed their running minimum.
- **First return only (layover).** A lit node is *usable* when its slant range
  ``R = sqrt(g^2 + d^2)`` is at least that of every nearer lit node, so that the slant range
  grows along the usable ground and every slant range ``r`` meets it once, at the first (nearest)
  such point: ``G(r)``. Farther ground at a range already met (a face steeper than the ray,
  layover) gets no sample.
- **Re-entry.** Where the usable ground starts again after a gap, the exact point inside the
  segment is found (the ray grazing the occluder meets it: ``g = c / (T - s)``; or its range
  first equals the gap's: the quadratic below) and the node before it is moved there.
- **Inverse.** On a segment ``d(g) = c + s g``, ``r^2 = g^2 + d(g)^2`` gives
  ``G(r) = (-s c + sqrt((1 + s^2) r^2 - c^2)) / (1 + s^2)``: exact for the piecewise linear
  profile and, on a flat floor (``s = 0``, ``c = h``), the flat transform's ``sqrt(r^2 - h^2)``.
  Slant ranges inside a shadow's range span map linearly across the hidden ground (so
  footprints stay contiguous); the samples whose centres lie there are in shadow.
- **Nadir cut.** The valid ground starts where the ray's angle from the vertical reaches
  ``nadir_angle_deg``: the first usable point with ``g >= d tan(theta0)`` (``h tan(theta0)`` on a
  flat floor, docs/spec.md section 1).

Shapes: ``K + 1`` nodes per side, sides stacked as rows ``(2, K + 1)`` (0 port, 1 starboard);
``Q`` slant ranges queried.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from sss_canonical_ros.core.elevation import ElevationModel, FloatArray

__all__ = [
    "BEYOND",
    "FLOOR",
    "PRECUT",
    "SHADOW",
    "SIDE_OFFSET",
    "WATER",
    "BeamPlaneProfile",
    "RangeMap",
    "TracedProfile",
    "flat_profile",
    "sample_profile",
    "trace",
    "trace_unchecked",
]

IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

# A query range beyond every usable node of a side finds this sentinel (ranges are < 1e6 m);
# the sides are searched together, side 1 shifted by SIDE_OFFSET.
_BEYOND_RANGE = 1e6
#: What :meth:`TracedProfile.locate` adds to the starboard side's queries (m).
SIDE_OFFSET = 4e6


@dataclass(frozen=True)
class BeamPlaneProfile:
    """The terrain of one ping's beam plane, per side near to far (module docstring).

    ``depth``, ``across_slope``, ``along_slope`` are ``(2, K + 1)``; ``depth`` is NaN from the
    first unknown node on (the profile ends there). ``altitude`` is the sonar's height above
    the terrain at nadir, m (``depth[:, 0]``).
    """

    spacing: float
    depth: FloatArray
    across_slope: FloatArray
    along_slope: FloatArray
    altitude: float

    @property
    def nodes(self) -> int:
        """``K + 1``, nodes per side."""
        return int(self.depth.shape[1])


def flat_profile(altitude: float, length: float) -> BeamPlaneProfile:
    """A flat floor ``altitude`` m below the sonar out to ``length`` m: two nodes per side.

    >>> p = flat_profile(10.0, 50.0)
    >>> p.depth.tolist(), p.spacing
    ([[10.0, 10.0], [10.0, 10.0]], 50.0)
    """
    zeros = np.zeros((2, 2))
    return BeamPlaneProfile(float(length), np.full((2, 2), float(altitude)), zeros, zeros,
                            float(altitude))


def _bridge(z: FloatArray, max_run: int) -> FloatArray:
    """``z`` ``(L, P)`` with NaN runs of at most ``max_run`` along axis 1 that have a finite
    node on both sides replaced by the line between those nodes (in place)."""
    bad = ~np.isfinite(z)
    if max_run < 1 or not bad.any():
        return z
    idx = np.arange(z.shape[1])
    last = np.maximum.accumulate(np.where(bad, -1, idx), axis=1)
    nxt = np.minimum.accumulate(np.where(bad, z.shape[1], idx)[:, ::-1], axis=1)[:, ::-1]
    fill = bad & (last >= 0) & (nxt < z.shape[1]) & (nxt - last <= max_run + 1)
    if fill.any():
        rows, cols = np.nonzero(fill)
        a, b = last[rows, cols], nxt[rows, cols]
        za, zb = z[rows, a], z[rows, b]
        z[rows, cols] = za + (zb - za) * ((cols - a) / (b - a))
    return z


def sample_profile(
    dem: ElevationModel, x: float, y: float, heading_deg: float, spacing: float, nodes: int,
    *, altitude: float | None = None, sonar_z: float | None = None, max_hole: int = 0,
) -> tuple[BeamPlaneProfile | None, float]:
    """The beam-plane profile of a ping at ``(x, y)``, heading ``heading_deg``, with ``nodes``
    (``K + 1``) nodes of ``spacing`` m per side; and the DEM's elevation at the nadir.

    The sonar stands ``altitude`` m above the terrain at nadir, or at elevation ``sonar_z``
    (the pose's, m up); give one. Returns ``(None, z_nadir)`` when the nadir's elevation is
    unknown (``z_nadir`` NaN: outside the DEM) or the sonar is not above it.
    """
    k = nodes - 1
    psi = math.radians(heading_deg)
    sx, sy = math.cos(psi), -math.sin(psi)  # starboard (docs/spec.md section 6.1)
    fx, fy = math.sin(psi), math.cos(psi)  # forward
    offsets, along = _line_offsets(k, spacing)  # (2K + 5,) signed, starboard +; (3, 1)
    px = offsets * sx
    px = px + (along * fx + x)
    py = offsets * sy
    py = py + (along * fy + y)
    z = np.asarray(dem.heights(px, py), dtype=np.float64).reshape(3, -1)
    known = bool(np.isfinite(z).all())
    if not known:
        z = _bridge(z.copy(), max_hole)
    z_nadir = float(z[0, k + 2])
    height = (sonar_z - z_nadir) if sonar_z is not None else altitude
    if height is None or not (math.isfinite(z_nadir) and math.isfinite(height) and height > 0):
        return None, z_nadir
    step = 2.0 * spacing  # the along-track lines, and the across differences, two nodes away
    centre = z[0, 2:-2]
    across = z[0, 4:] - z[0, :-4]  # d z / d offset over +-2 nodes, nodes -K .. K
    across *= 0.25 / spacing
    along_slope = z[1, 2:-2] - z[2, 2:-2]
    along_slope *= 0.5 / step
    if not known:
        across = _fill_slopes(across, z[0], spacing)
        along_slope = _fill_along(along_slope, z, step)
    # Sides near to far: port is the line reversed (node j at offset -j), its outward slope
    # the negative of d z / d offset.
    sides = _side_nodes(k)
    depth = centre.take(sides)
    np.subtract(z_nadir + height, depth, out=depth)
    if not known:
        depth[~np.logical_and.accumulate(np.isfinite(depth), axis=1)] = np.nan  # ends at a hole
    across_sides = across.take(sides)
    across_sides[0] *= -1.0
    return BeamPlaneProfile(
        spacing=float(spacing), depth=depth, across_slope=across_sides,
        along_slope=along_slope.take(sides), altitude=float(height),
    ), z_nadir


@functools.lru_cache(maxsize=8)
def _line_offsets(k: int, spacing: float) -> tuple[FloatArray, FloatArray]:
    """Signed offsets of the nodes ``-(K + 2) .. K + 2`` (two more each way for the slopes) and
    the along-track offsets of the centre, fore and aft lines ``(3, 1)``."""
    step = 2.0 * spacing
    return (spacing * np.arange(-(k + 2), k + 3, dtype=np.float64),
            np.array([[0.0], [step], [-step]]))


def _fill_slopes(across: FloatArray, line: FloatArray, spacing: float) -> FloatArray:
    """Across-track slopes where the central difference is unknown: one-sided (one node), else
    0 (the nodes ``-K .. K`` of ``line`` ``(2K + 5,)``)."""
    forward = (line[3:-1] - line[2:-2]) * (1.0 / spacing)
    backward = (line[2:-2] - line[1:-3]) * (1.0 / spacing)
    out = np.where(np.isfinite(across), across, forward)
    out = np.where(np.isfinite(out), out, backward)
    return np.where(np.isfinite(out), out, 0.0)


def _fill_along(along: FloatArray, z: FloatArray, step: float) -> FloatArray:
    """Along-track slopes where the fore or aft line is unknown: one-sided, else 0."""
    one_sided = np.where(np.isfinite(z[1, 2:-2]), z[1, 2:-2] - z[0, 2:-2],
                         z[0, 2:-2] - z[2, 2:-2]) * (1.0 / step)
    out = np.where(np.isfinite(along), along, one_sided)
    return np.where(np.isfinite(out), out, 0.0)


@functools.lru_cache(maxsize=8)
def _side_nodes(k: int) -> IntArray:
    """``(2, K + 1)`` indices into a line of nodes ``-K .. K``: port ``0 .. -K``, starboard
    ``0 .. K``."""
    return np.stack([np.arange(k, -1, -1), np.arange(k, 2 * k + 1)])


@dataclass(frozen=True)
class RangeMap:
    """Where slant ranges ``(Q,)`` meet the terrain, per side ``(2, Q)``.

    ``ground`` is the horizontal ground range ``G(r)`` (m; non-decreasing in ``r``: 0 before the
    nadir cut, linear in ``r`` across a shadow, the last usable node's beyond the profile);
    ``kind`` says what ``r`` meets (:data:`PRECUT`, :data:`FLOOR`, :data:`SHADOW`,
    :data:`BEYOND`, :data:`WATER`); ``segment`` is the flat index into the traced profile's
    tables of the segment holding it.
    """

    ground: FloatArray
    kind: npt.NDArray[np.int8]
    segment: IntArray


#: What a slant range meets (:attr:`RangeMap.kind`): the first valid segment's line extended
#: back (ranges up to the nadir cut's: the nadir zone), lit terrain, a shadow's range span,
#: nothing known (beyond the profile), or nothing at all (the water column: shorter than the
#: line's nearest point).
PRECUT, FLOOR, SHADOW, BEYOND, WATER = 0, 1, 2, 3, 4

# Table rows (TracedProfile._table): the depth line d = c + s g, and r cos(i) = a + b g + e g^2
# (the incidence's numerator, core/terrain_transform.py) of every segment.
_S, _C, _A, _B, _E = range(5)


@dataclass(frozen=True)
class TracedProfile:
    """A profile traced (module docstring): the usable nodes and what the lookups need.

    Per node ``(2, K + 1)``: ``ground`` (m; the nadir-cut and re-entry nodes moved into their
    segments), ``depth``, ``slant`` (``R``), ``usable``, ``reach`` (the largest usable slant
    range up to the node); per side ``(2,)``: ``nadir_cut`` (m, where the valid ground starts;
    inf: nowhere), ``cut_range`` (its slant range), ``valid_nodes`` (nodes before the profile
    ends), ``truncated`` (it ended at unknown terrain before its length); per gap (hidden
    ground between usable ground) ``(L,)``: ``gap_near``, ``gap_far`` (the largest slant range
    before it and the range where the ground is usable again: no larger for a layover gap,
    which has no range span) and ``gap_sides``; ``has_gaps``.
    """

    ground: FloatArray
    depth: FloatArray
    slant: FloatArray
    usable: BoolArray
    reach: FloatArray
    nadir_cut: FloatArray
    cut_range: FloatArray
    valid_nodes: IntArray
    truncated: BoolArray
    gap_near: FloatArray
    gap_far: FloatArray
    gap_sides: IntArray
    has_gaps: bool
    _last_reach: float  # the smaller side's largest usable slant range
    _clamp_precut: bool  # on some side the range falls along the first valid segment
    _cut_ground: FloatArray  # (2, 1) nadir_cut, finite
    _envelope: FloatArray  # (2 (K + 2),) searched: reach per side, padded, side 1 shifted
    _table: FloatArray  # (12, 2 (K + 2)) per segment (at its far node): the rows _S .. _RB
    _kind: npt.NDArray[np.int8]  # (2 (K + 2),) what a range ending in the segment meets
    _ground_rows: FloatArray = field(init=False, repr=False)  # (2 (K + 2), 4): _A2 .. _IA
    _gap_rows: FloatArray = field(init=False, repr=False)  # (2 (K + 2), 3): _GA .. _RB
    _sample_rows: FloatArray = field(init=False, repr=False)  # (2 (K + 2), 5): _S, _C, _A ..

    def __post_init__(self) -> None:
        tab = self._table
        for name, rows in (("_ground_rows", [_A2, _C2, _SC, _IA]), ("_gap_rows", [_GA, _GB, _RB]),
                           ("_sample_rows", [_S, _C, _A, _B, _E])):
            object.__setattr__(self, name, np.ascontiguousarray(tab[rows].T))

    def locate(self, ranges: FloatArray, queries: FloatArray | None = None,
               squares: FloatArray | None = None, step: float = 0.0) -> RangeMap:
        """Where every slant range ``(Q,)`` (non-decreasing, ``< 1e6`` m) meets each side.

        A range inside a gap's range span maps to the gap's near end, but within ``step`` (the
        slant resolution, when the ranges are sample edges) of its far end, to the far end: so
        the footprint of the sample straddling either end stops at the hidden ground, and the
        hidden ground lies in a footprint of the shadow. ``queries`` (``ranges`` followed by
        ``ranges + 4e6``: the sides searched as one) and ``squares`` (``ranges ** 2``), when
        the caller has them at hand.
        """
        nq = ranges.shape[0]
        if queries is None:
            queries = np.concatenate([ranges, ranges + SIDE_OFFSET])
        if squares is None:
            squares = ranges * ranges
        # The segment of each query: how many envelope values lie below it (both sorted; a
        # count from the few nodes rather than a search for each of the many ranges).
        after = np.searchsorted(queries, self._envelope, side="right")
        seg = np.cumsum(np.bincount(after, minlength=2 * nq + 1)[:2 * nq]).reshape(2, nq)
        kind = self._kind.take(seg)
        # The range falls along the first valid segment on some side: its line, extended
        # back, would be met again beyond the cut (or its nearest point lies there).
        precut = kind == PRECUT if self._clamp_precut else None
        # G(r) = (sqrt((1 + s^2) r^2 - c^2) - s c) / (1 + s^2) on the line d = c + s g. (The
        # rows are gathered as one block: several times cheaper than one row at a time.)
        a2, c2, sc, ia = _gather(self._ground_rows, seg)
        ground = a2
        ground *= squares
        ground -= c2
        # A range shorter than the line's nearest point never meets it: the water column.
        np.copyto(kind, WATER, where=ground <= 0.0)
        np.maximum(ground, 0.0, out=ground)
        np.sqrt(ground, out=ground)
        ground -= sc
        ground *= ia
        if precut is not None:
            np.minimum(ground, self._cut_ground, out=ground, where=precut)
        # A gap's ranges, and those beyond the last usable node, hold still (see above).
        if self.has_gaps or float(ranges[-1]) > self._last_reach:
            near, far, far_range = _gather(self._gap_rows, seg)
            np.copyto(near, far, where=ranges > far_range - step)
            np.copyto(ground, near, where=(kind == SHADOW) | (kind == BEYOND))
        return RangeMap(ground=ground, kind=kind, segment=seg)

    def depth_and_numerator(self, ground: FloatArray, segment: IntArray
                            ) -> tuple[FloatArray, FloatArray]:
        """At ``ground`` on ``segment`` (:class:`RangeMap`): the depth below the sonar (m) and
        ``r cos(i)``, which the depth and the unit normal's components (``1 / N``,
        ``(dz/dg) / N``), each linear along the segment, give as ``d / N + g (dz/dg) / N``."""
        s, c, a, b, e = _gather(self._sample_rows, segment)
        s *= ground
        s += c
        e *= ground
        e += b
        e *= ground
        e += a
        return s, e


#: What a slant range meets (:attr:`RangeMap.kind`): the first valid segment's line extended
#: back (ranges up to the nadir cut's: the nadir zone), lit terrain, a shadow's range span,
#: nothing known (beyond the profile), or nothing at all (the water column: shorter than the
#: line's nearest point).
PRECUT, FLOOR, SHADOW, BEYOND, WATER = 0, 1, 2, 3, 4

# Rows of TracedProfile._table, per segment: the depth line d = c + s g; for G(r) 1 + s^2, c^2,
# s c and 1 / (1 + s^2); r cos(i) = a + b g + e g^2 (incidence_numerator); and for a gap's or
# the beyond's ranges, the ground at its near and far ends and the far end's range.
_S, _C, _A2, _C2, _SC, _IA, _A, _B, _E, _GA, _GB, _RB = range(12)
_ROWS = 12


def _gather(rows: FloatArray, segment: IntArray) -> FloatArray:
    """``(R, *segment.shape)`` the ``(S, R)`` table ``rows`` at every ``segment``, each row
    contiguous."""
    block = rows.take(segment, axis=0)
    return np.ascontiguousarray(block.transpose((block.ndim - 1,) + tuple(range(block.ndim - 1))))


@functools.lru_cache(maxsize=8)
def _node_ground(spacing: float, n1: int) -> FloatArray:
    return spacing * np.arange(n1, dtype=np.float64)


def _tables(nodes: FloatArray, profile: BeamPlaneProfile, depth: FloatArray) -> FloatArray:
    """``(12, 2, K + 2)`` per segment (node ``k - 1`` to ``k``, stored at ``k``; column 0 copies
    column 1; column ``K + 1`` is for the beyond, left 0), from the nodes as sampled (before any
    node moves: a moved node stays on its segment's line); the gap rows are left 0."""
    across, along = profile.across_slope, profile.along_slope
    n1 = depth.shape[1]
    values = np.empty((3,) + depth.shape)  # depth, 1 / N, (dz/dg) / N at every node
    values[0] = depth
    np.multiply(across, across, out=values[1])
    values[1] += along * along
    values[1] += 1.0
    np.sqrt(values[1], out=values[1])
    np.divide(1.0, values[1], out=values[1])
    np.multiply(across, values[1], out=values[2])
    t = np.zeros((_ROWS, 2, n1 + 1))
    slope = np.empty_like(values)
    np.subtract(values[..., 1:], values[..., :-1], out=slope[..., 1:])
    slope[..., 1:] *= 1.0 / (nodes[1] - nodes[0])
    slope[..., 0] = slope[..., 1]
    at0 = values - slope * nodes  # each line's value at g = 0 (column 0 gets node 0's own)
    at0[..., 0] = at0[..., 1]
    view = t[:, :, :n1]
    s, c = slope[0], at0[0]
    u1, u0, w1, w0 = slope[1], at0[1], slope[2], at0[2]
    view[_S], view[_C] = s, c
    np.multiply(s, s, out=view[_A2])
    view[_A2] += 1.0
    np.multiply(c, c, out=view[_C2])
    np.multiply(s, c, out=view[_SC])
    np.divide(1.0, view[_A2], out=view[_IA])
    # (c + s g)(u0 + u1 g) + g (w0 + w1 g) = c u0 + (c u1 + s u0 + w0) g + (s u1 + w1) g^2
    np.multiply(c, u0, out=view[_A])
    view[_B] = c * u1 + s * u0 + w0
    view[_E] = s * u1 + w1
    return t


def trace(profile: BeamPlaneProfile, tan_nadir: float, tolerance: float = 0.0
          ) -> TracedProfile:
    """Trace ``profile``: visibility, the nadir cut, first-return ground, re-entries.

    ``tolerance`` (m): a lit node whose slant range falls short of a nearer one's by no more
    than this is usable still (the transform gives half a sample: a dip of the range within a
    sample is no layover at the sonar's resolution).

    >>> t = trace(flat_profile(10.0, 50.0), math.tan(math.radians(30.0)))
    >>> round(float(t.nadir_cut[0]), 6), t.locate(np.array([5.0, 20.0])).ground[1].round(6).tolist()
    (5.773503, [0.0, 17.320508])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return trace_unchecked(profile, tan_nadir, tolerance)


def trace_unchecked(profile: BeamPlaneProfile, tan_nadir: float, tolerance: float = 0.0
                    ) -> TracedProfile:
    """:func:`trace` without its floating-point error state (the caller sets one: the depth
    over the nadir's ground range 0 is +inf, and the profile may end in NaN)."""
    depth = profile.depth.copy()  # the cut and re-entry nodes move
    n1 = depth.shape[1]
    nodes = _node_ground(profile.spacing, n1)
    ground = np.repeat(nodes[np.newaxis], 2, axis=0)
    valid_nodes = np.count_nonzero(np.isfinite(depth), axis=1)
    # The nadir's depression tangent is +inf (depth > 0 over 0); NaN from the profile's end on
    # propagates through the running minimum, and NaN is never lit.
    tangent = depth / nodes
    lit = tangent <= np.minimum.accumulate(tangent, axis=1)
    slant = np.hypot(ground, depth)
    table = _tables(nodes, profile, depth)
    cut = _cut(ground, depth, slant, table, lit, tan_nadir)
    post = np.arange(n1) >= np.array([[cut[0]], [cut[1]]])
    # Usable: lit, from the cut on, and not (beyond the tolerance) short of the running
    # maximum of those nodes' slant ranges.
    lit &= post
    reach = np.maximum.accumulate(np.where(lit, slant, -np.inf), axis=1)
    usable = lit.copy()
    usable[:, 1:] &= slant[:, 1:] >= reach[:, :-1] - tolerance
    entry_side, entry = np.nonzero(usable[:, 1:] > usable[:, :-1])
    entry += 1
    inner = entry - 1 > np.array(cut)[entry_side]  # a gap after the cut node, not the cut
    entry_side, entry = entry_side[inner], entry[inner]
    gap_near = gap_far = np.empty(0)
    if entry.size:
        steepest = np.minimum.accumulate(tangent, axis=1)[entry_side, entry - 1]
        gap_near = reach[entry_side, entry - 1]  # the largest usable range before the gap
        _reenter(ground, depth, slant, table, entry_side, entry, steepest,
                 gap_near - tolerance, lit[entry_side, entry - 1])
        usable[entry_side, entry - 1] = True
        gap_far = slant[entry_side, entry - 1]
        np.maximum(reach[entry_side, entry - 1], gap_far, out=gap_far)  # a copy: fancy index
        reach[entry_side, entry - 1] = gap_far
    envelope, kinds, padded = _lookups(ground, slant, reach, usable, post, valid_nodes, table,
                                       cut, entry_side, entry)
    found = [k < n1 for k in cut]
    cut_ground = np.array([[ground[i, k] if found[i] else 0.0] for i, k in enumerate(cut)])
    falls = any(found[i] and k + 1 < n1 and slant[i, k + 1] < slant[i, k]
                for i, k in enumerate(cut))
    return TracedProfile(
        ground=ground, depth=depth, slant=slant, usable=usable, reach=reach,
        nadir_cut=np.array([ground[i, k] if found[i] else np.inf for i, k in enumerate(cut)]),
        cut_range=np.array([slant[i, k] if found[i] else np.inf for i, k in enumerate(cut)]),
        valid_nodes=valid_nodes, truncated=valid_nodes < n1,
        gap_near=gap_near, gap_far=gap_far, gap_sides=entry_side, has_gaps=bool(entry.size),
        _last_reach=min(float(reach[i, int(valid_nodes[i]) - 1]) if valid_nodes[i] else -1.0
                        for i in (0, 1)),
        _clamp_precut=falls, _cut_ground=cut_ground,
        _envelope=envelope, _table=padded, _kind=kinds,
    )


def _cut(ground: FloatArray, depth: FloatArray, slant: FloatArray, table: FloatArray,
         lit: BoolArray, tan_nadir: float) -> list[int]:
    """The nadir cut per side: the first lit node past ``g = d tan(theta0)``, moved (in place)
    to the crossing when the segment before it is lit; ``K + 1`` where there is none."""
    n1 = depth.shape[1]
    past = ground - tan_nadir * depth >= 0.0
    past &= lit
    first = np.argmax(past, axis=1).tolist()
    cut = []
    for side, k in enumerate(first):
        if not past[side, k]:
            cut.append(n1)
            continue
        if k > 0 and lit[side, k - 1]:
            s, c = float(table[_S, side, k]), float(table[_C, side, k])
            g = min(max(c * tan_nadir / (1.0 - s * tan_nadir), float(ground[side, k - 1])),
                    float(ground[side, k]))
            d = c + s * g
            k -= 1
            ground[side, k], depth[side, k], slant[side, k] = g, d, math.hypot(g, d)
        cut.append(k)
    return cut


def _lookups(ground: FloatArray, slant: FloatArray, reach: FloatArray, usable: BoolArray,
             post: BoolArray, valid_nodes: IntArray, table: FloatArray, cut: list[int],
             entry_side: IntArray, entry: IntArray,
             ) -> tuple[FloatArray, npt.NDArray[np.int8], FloatArray]:
    """Complete ``table`` (``(12, 2, K + 2)``, its last column the beyond) and return the
    searched envelope and the kind of every segment, padded alike; all flattened side after
    side."""
    n1 = reach.shape[1]
    envelope = np.full((2, n1 + 1), _BEYOND_RANGE)
    # Before the cut node: below every range (so the ranges up to the cut's find the cut node).
    np.copyto(envelope[:, :n1], np.where(post, reach, -1.0))
    kinds = np.full((2, n1 + 1), BEYOND, dtype=np.int8)
    kinds[:, 1:n1] = np.where(usable[:, 1:] & usable[:, :-1], FLOOR, SHADOW)
    kinds[entry_side, entry - 1] = SHADOW  # the hidden ground before each re-entry
    for side in (0, 1):
        k, end = cut[side], int(valid_nodes[side])
        kinds[side, :min(k + 1, end)] = PRECUT
        if end < n1:
            envelope[side, end:n1] = _BEYOND_RANGE
            kinds[side, end:] = BEYOND
        if k + 1 < end:
            # Ranges up to the cut's meet the first valid segment's line extended back: exact
            # for the sample whose footprint straddles the cut (its centre may lie before it),
            # short of the cut for the others (their footprints clip to nothing).
            table[:, side, k] = table[:, side, k + 1]
        # Beyond the last usable node the ground stays where it ends (finite, unlit).
        usable_nodes = np.flatnonzero(usable[side, :end])
        table[:, side, end:] = 0.0
        table[_GA:_RB, side, end:] = ground[side, usable_nodes[-1]] if usable_nodes.size else 0.0
    envelope[1] += SIDE_OFFSET
    if entry.size:
        _gap_ends(ground, slant, usable, table, kinds)
    # A gap's and the beyond's ranges take the rows _GA .. _RB; their quadratic must still
    # meet them (so that they are not taken for the water column).
    held = kinds >= SHADOW
    table[_A2][held] = 1.0
    table[_C2][held] = 0.0
    return envelope.reshape(-1), kinds.reshape(-1), table.reshape(_ROWS, -1)


def _gap_ends(ground: FloatArray, slant: FloatArray, usable: BoolArray, table: FloatArray,
              kinds: npt.NDArray[np.int8]) -> None:
    """The near and far ends of every gap segment (in place): the last usable node before it
    and its far node (a re-entry's moved node)."""
    side, k = np.nonzero(kinds[:, :-1] == SHADOW)
    prev = np.maximum.accumulate(np.where(usable, np.arange(usable.shape[1]), 0), axis=1)
    p = prev[side, k - 1]
    table[_GA, side, k] = ground[side, p]
    table[_GB, side, k] = ground[side, k]
    table[_RB, side, k] = slant[side, k]


def _reenter(ground: FloatArray, depth: FloatArray, slant: FloatArray, table: FloatArray,
             side: IntArray, entry: IntArray, occluder: FloatArray, reached: FloatArray,
             lit_before: BoolArray) -> None:
    """Move node ``entry - 1`` of each re-entry to where the usable ground starts again inside
    segment ``(entry - 1, entry)`` (in place): where the ray grazing the occluder meets it, or
    (layover) where its range first reaches ``reached``, whichever is farther."""
    g0, g1 = ground[side, entry - 1], ground[side, entry]
    s, c = table[_S, side, entry], table[_C, side, entry]  # the segment's line
    shadow_end = np.where(lit_before, g0, c / (occluder - s))
    shadow_end = np.where(np.isfinite(shadow_end), shadow_end, g0)
    shadow_end = np.minimum(np.maximum(shadow_end, g0), g1)
    a = 1.0 + s * s
    disc = np.maximum(a * reached * reached - c * c, 0.0)
    range_end = np.minimum(np.maximum((np.sqrt(disc) - s * c) / a, g0), g1)
    at_range: BoolArray = (np.hypot(shadow_end, c + s * shadow_end) < reached) & (
        range_end > shadow_end)
    g = np.where(at_range, range_end, shadow_end)
    d = c + s * g
    ground[side, entry - 1] = g
    depth[side, entry - 1] = d
    slant[side, entry - 1] = np.where(at_range, reached, np.hypot(g, d))
