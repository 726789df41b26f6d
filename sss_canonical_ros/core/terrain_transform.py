"""The terrain-aware canonical transform of one ping: the flat seafloor of docs/spec.md
section 1 replaced by a DEM (docs/terrain.md).

Per ping, :class:`TerrainTransform` takes the raw display row, the ping's pose
``(x, y, heading, roll)`` in the DEM's (the poses') frame and its altitude (or the pose's z,
``vertical_reference: pose``), samples the terrain of its beam plane (core/terrain.py) and traces
every slant-range sample to its first intersection with it. Each sample then has:

- its **horizontal ground range** ``G(r)``: the footprints ``[G(r_j), G(r_j+1)]`` are spread over
  the same :class:`~sss_canonical_ros.core.geometry.GroundGrid` as the flat transform (horizontal
  across-track ground range from the nadir, the layout of docs/spec.md section 2), so every
  output keeps its layout and the world position of docs/spec.md section 6.1 holds: a bin of
  offset ``o`` lies at ``(x + o cos psi, y - o sin psi)`` (core.pose.column_world_positions);
- the **depression of its ray** ``phi`` (``sin phi = d / r``, ``cos phi = g / r``) for the beam
  pattern, about each side's axis ``depression_deg -/+ roll`` as in docs/spec.md section 6.1;
- its **incidence on the DEM's local 3-D normal** ``n ~ (-dz/da, -dz/dg, 1)``:
  ``cos i = (d + g dz/dg) / (r N)``, ``sin i = sqrt((g - d dz/dg)^2 + r^2 (dz/da)^2) / (r N)``,
  ``N = sqrt(1 + (dz/dg)^2 + (dz/da)^2)``, for the Lambertian law (the adaptive law learns its
  angular response against it).

Samples in acoustic shadow (and its fringe: lit more obliquely than ``max_incidence_deg``, 80
by default, from the normal, or from behind), in a layover gap, or beyond the DEM are NaN and
counted. The nadir cut is where the ray's angle from the vertical
reaches ``nadir_angle_deg``. A ping whose nadir is outside the DEM (or without a pose, or whose
sonar is not above the DEM) falls back to the flat model at its altitude, counted by reason:
the flat model is the same tracer over a flat floor, so that both share one adaptive state and
a flat DEM gives the flat transform's output (to round-off; a property test holds it to 1e-5).
Numpy only, no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sss_canonical_ros.core.adaptive import ADAPTIVE, AngularResponse, fixed_part
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.elevation import ElevationModel, FloatArray
from sss_canonical_ros.core.enums import TerrainFallback, VerticalReference
from sss_canonical_ros.core.geometry import GroundGrid, SlantGeometry, make_ground_grid
from sss_canonical_ros.core.intensity import (
    beam_axis_coefficients,
    beam_k,
    inverse_beam_patterns,
    inverse_lambertian,
    side_depressions,
)
from sss_canonical_ros.core.resample import MIN_COVER_FRACTION, Pieces, bin_means
from sss_canonical_ros.core.terrain import (
    BEYOND,
    FLOOR,
    SHADOW,
    SIDE_OFFSET,
    BeamPlaneProfile,
    TracedProfile,
    flat_profile,
    sample_profile,
    trace_unchecked,
)
from sss_canonical_ros.core.transform import ground_grid_for, sides_to_display

__all__ = ["GRAZING_MARGIN", "HOLE_CELLS", "MAX_INCIDENCE_DEG", "SampleGeometry",
           "TerrainCounts", "TerrainPing", "TerrainTransform"]

# Up to this many samples of a ping with a footprint on the grid left out (shadows), bin means
# are taken over all and corrected, rather than over a mask (cheaper).
_FEW_LEFT_OUT = 64
#: Holes in the DEM up to this many cells long are bridged linearly along the profile.
HOLE_CELLS = 3.0
#: Samples lit more obliquely than this from the DEM's normal are a shadow's fringe (deg): their
#: echo is at the noise floor (docs/terrain.md has the measured trade-off)...
MAX_INCIDENCE_DEG = 80.0
#: ... unless the flat floor at that range is lit nearly as obliquely: the limit is then the
#: flat floor's cos(incidence) less this (about 2 deg more oblique at far range).
GRAZING_MARGIN = math.sin(math.radians(2.0))


class SampleGeometry(NamedTuple):
    """Where every slant-range sample of one ping meets the terrain, per side ``(2, n)`` near
    to far (:meth:`TerrainTransform.geometry`): ``ground`` range (m, horizontal from the nadir),
    ``depth`` below the sonar (m), ``depression_deg`` of the ray, ``incidence_deg`` on the
    DEM's normal, NaN where the sample meets no lit terrain; ``kind``
    (core.terrain.PRECUT, FLOOR, SHADOW, BEYOND); ``nadir_cut`` ``(2,)`` m; ``fallback`` as
    :class:`TerrainPing`'s (the geometry is then the flat floor's); ``altitude`` (m)."""

    ground: FloatArray
    depth: FloatArray
    depression_deg: FloatArray
    incidence_deg: FloatArray
    kind: np.ndarray
    nadir_cut: FloatArray
    fallback: TerrainFallback | None
    altitude: float


class TerrainPing(NamedTuple):
    """One ping's canonical row and what the terrain did to it.

    ``row`` ``(2m,)`` float32 in display order; ``fallback`` None when the DEM's terrain was
    used, else why the flat model was (the row is then the flat transform's, all NaN without a
    valid altitude); ``altitude`` the sonar's height above the terrain at nadir (m; the
    altitude given for a fallback); ``dem_nadir`` the DEM's elevation under the sonar (NaN
    outside); ``shadow``, ``layover``, ``beyond_dem``: samples NaN for those reasons.
    """

    row: np.ndarray
    fallback: TerrainFallback | None
    altitude: float
    dem_nadir: float
    shadow: int = 0
    layover: int = 0
    beyond_dem: int = 0

    @property
    def on_terrain(self) -> bool:
        """True when the ping was traced against the DEM."""
        return self.fallback is None


@dataclass
class TerrainCounts:
    """Running totals of a run's terrain pings (for summaries and diagnostics)."""

    pings: int = 0
    on_terrain: int = 0
    fallbacks: dict[TerrainFallback, int] = field(default_factory=dict)
    shadow_samples: int = 0
    layover_samples: int = 0
    beyond_dem_samples: int = 0

    def add(self, ping: TerrainPing) -> None:
        """Count one ping."""
        self.pings += 1
        if ping.fallback is None:
            self.on_terrain += 1
        else:
            self.fallbacks[ping.fallback] = self.fallbacks.get(ping.fallback, 0) + 1
        self.shadow_samples += ping.shadow
        self.layover_samples += ping.layover
        self.beyond_dem_samples += ping.beyond_dem

    def as_dict(self) -> dict[str, int]:
        """Plain counts, every fallback reason included (0 where none)."""
        out = {"pings": self.pings, "on_terrain": self.on_terrain}
        for reason in TerrainFallback:
            out[f"flat_{reason.value}"] = self.fallbacks.get(reason, 0)
        out.update(shadow_samples=self.shadow_samples, layover_samples=self.layover_samples,
                   beyond_dem_samples=self.beyond_dem_samples)
        return out


@dataclass(frozen=True)
class _Slant:
    """Per-sample constants of one slant layout."""

    edges: FloatArray
    centres: FloatArray
    inv_centres: FloatArray
    ranges: FloatArray  # (2n + 1,) edges and centres interleaved: edge j at 2j, centre at 2j+1
    squares: FloatArray  # ranges ** 2
    shifted: FloatArray  # ranges + 4e6 (core.terrain.TracedProfile.locate: both sides at once)

    @classmethod
    def of(cls, n: int, config: CanonicalConfig) -> _Slant:
        layout = SlantGeometry(n, config.slant_resolution, config.first_sample_range)
        edges, centres = layout.edges, layout.centres
        ranges = np.empty(2 * n + 1)
        ranges[0::2], ranges[1::2] = edges, centres
        return cls(edges, centres, 1.0 / centres, ranges, ranges * ranges,
                   ranges + SIDE_OFFSET)

    def window(self, k0: int, k1: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The interleaved ranges of samples ``[k0, k1)``, the queries of both sides and the
        squares: the arguments of core.terrain.TracedProfile.locate."""
        part = slice(2 * k0, 2 * k1 + 1)
        ranges = self.ranges[part]
        return ranges, np.concatenate([ranges, self.shifted[part]]), self.squares[part]


@dataclass(frozen=True)
class _Samples:
    """What the trace says of the samples ``[k0, k1)`` of both sides ``(2, k1 - k0)``."""

    k0: int
    edges: FloatArray  # (2, k1 - k0 + 1) footprint edges, clipped to the valid interval
    factor: FloatArray  # 1 / (B L) (anything where not defined: masked)
    defined: np.ndarray  # bool: lit terrain with a finite factor
    theta_deg: FloatArray  # incidence on the normal, NaN off the lit terrain
    learn: np.ndarray  # bool: the adaptive law learns from it (inside the valid interval)
    shadow: int
    layover: int
    beyond_dem: int


def _window_sides(row: np.ndarray, k0: int, k1: int) -> FloatArray:
    """A display row ``(2n,)`` -> ``(2, k1 - k0)`` float64 samples ``k0 .. k1 - 1`` near to far
    (port sample ``j`` sits at display column ``n - 1 - j``)."""
    n = row.shape[0] // 2
    sides = np.empty((2, k1 - k0))
    sides[0] = row[n - 1 - k0:(n - 1 - k1 if k1 < n else None):-1]
    sides[1] = row[n + k0:n + k1]
    return sides


def _one_row(raw: object) -> np.ndarray:
    row = np.asarray(raw)
    if row.dtype.kind not in "uif":
        raise ValueError(f"a raw ping must be a real integer or float row, got dtype {row.dtype}")
    if row.ndim != 1 or row.shape[0] == 0 or row.shape[0] % 2:
        raise ValueError(f"a raw ping must be one display row (2n,) with n > 0, got shape "
                         f"{row.shape}")
    return row


class TerrainTransform:
    """The terrain-aware canonical transform, one ping at a time (module docstring).

    Args:
        config: the transform's parameters (docs/spec.md section 1).
        dem: the DEM in the poses' frame (core.elevation.ElevationModel, e.g. the GeoTIFF of
            ``io.bathymetry.Bathymetry``); None: every ping flat (counted ``no_dem``).
        vertical_reference: ``altitude`` (the DEM under the sonar plus the ping's altitude) or
            ``pose`` (the pose's z, an elevation in the DEM's datum).
        grid: the run's ground grid (default: fixed by the first ping, as the flat transform).
        profile_spacing: node spacing of the beam-plane profile, m (default: half a DEM cell,
            at least half a ground bin).
        max_incidence_deg: a sample lit more obliquely than this (from the DEM's normal) is
            a shadow's fringe: its echo is below the noise, and dividing by the law would
            only amplify the noise; NaN and counted as shadow. Where the flat floor at that
            range is lit nearly as obliquely, the limit is 2 deg or so past the flat floor's
            incidence (:data:`GRAZING_MARGIN`).

    >>> from sss_canonical_ros.core.elevation import GridElevation
    >>> cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05,
    ...                       lambertian_law="cos2")
    >>> dem = GridElevation(np.full((80, 80), -40.0), west=-40.0, north=40.0, cell=1.0)
    >>> t = TerrainTransform(cfg, dem)
    >>> raw = np.full(2 * 1000, 500, dtype=np.uint16)        # 2 x 1000 samples, 30 m a side
    >>> p = t.ping(raw, 6.0, x=0.0, y=0.0, heading_deg=90.0)  # a flat DEM: the flat transform
    >>> from sss_canonical_ros.core import canonicalize
    >>> bool(np.allclose(p.row, canonicalize(raw, 6.0, cfg), rtol=1e-5, equal_nan=True))
    True
    >>> t.ping(raw, 6.0, x=500.0, y=0.0, heading_deg=90.0).fallback   # off the DEM: flat
    <TerrainFallback.OUTSIDE_DEM: 'outside_dem'>
    """

    def __init__(self, config: CanonicalConfig, dem: ElevationModel | None, *,
                 vertical_reference: VerticalReference | str = VerticalReference.ALTITUDE,
                 grid: GroundGrid | None = None, profile_spacing: float | None = None,
                 max_incidence_deg: float = MAX_INCIDENCE_DEG) -> None:
        if not isinstance(config, CanonicalConfig):
            raise TypeError(f"config must be a CanonicalConfig, got {type(config).__name__}")
        self._config = config
        self._dem = dem
        self.vertical_reference = VerticalReference(vertical_reference)
        self._grid = grid
        if grid is None and config.max_ground_range > 0:
            self._grid = make_ground_grid(config.ground_resolution, config.max_ground_range)
        cell = dem.cell_size if dem is not None else math.inf
        if not (math.isfinite(cell) and cell > 0) and dem is not None:
            raise ValueError(f"the DEM's cell size must be a positive number of metres, got "
                             f"{cell!r}")
        if profile_spacing is None:
            profile_spacing = max(0.5 * cell, 0.5 * config.ground_resolution) \
                if dem is not None else config.ground_resolution
        if not (math.isfinite(profile_spacing) and profile_spacing > 0):
            raise ValueError(f"profile_spacing must be > 0 m, got {profile_spacing!r}")
        self.profile_spacing = float(profile_spacing)
        self._max_hole = int(HOLE_CELLS * cell / self.profile_spacing) if dem is not None else 0
        if not 0.0 < max_incidence_deg <= 90.0:
            raise ValueError(f"max_incidence_deg must be in (0, 90], got {max_incidence_deg!r}")
        self._cos_grazing = math.cos(math.radians(max_incidence_deg))
        self._k = beam_k(config.beam_width_deg)
        self._beam_nulls = config.beam_correction and self._k >= math.pi  # B has a null in view
        self._level_axes = beam_axis_coefficients(
            np.full((2, 1), config.depression_deg), self._k)  # (2 sides, 1, 2)
        self._tan_nadir = math.tan(math.radians(config.nadir_angle_deg))
        self._sin_nadir = math.sin(math.radians(config.nadir_angle_deg))
        self._slant: _Slant | None = None
        self._adaptive = (AngularResponse(int(config.adaptive_window), config.nadir_angle_deg)
                          if config.lambertian_law == ADAPTIVE else None)
        self.counts = TerrainCounts()

    @property
    def config(self) -> CanonicalConfig:
        """The configuration this transform runs with."""
        return self._config

    @property
    def grid(self) -> GroundGrid | None:
        """The fixed ground grid, or None before the first ping when it is automatic."""
        return self._grid

    def grid_for(self, n_samples: int) -> GroundGrid:
        """The grid, fixing it from ``n_samples`` per side if need be (GridError if too large)."""
        if self._grid is None:
            self._grid = ground_grid_for(self._config, n_samples)
        return self._grid

    def ping(self, raw: object, altitude: float, x: float, y: float, heading_deg: float,
             roll_deg: float = 0.0, z: float = math.nan) -> TerrainPing:
        """The canonical row of one ping ``(2n,)`` and its terrain counts (module docstring).

        ``altitude`` (m above the seafloor at nadir; NaN when unknown) serves
        ``vertical_reference: altitude`` and every flat fallback; ``z`` (m, up) the reference
        ``pose``. ``x``, ``y`` in the DEM's frame, ``heading_deg`` clockwise from north,
        ``roll_deg`` REP 103 (0 or NaN: level).
        """
        row = _one_row(raw)
        grid, slant, (profile, fallback, z_nadir) = self._prepare(
            row.shape[0] // 2, altitude, x, y, heading_deg, z)
        if profile is None:
            result = TerrainPing(np.full(grid.width, np.nan, dtype=np.float32), fallback,
                                 float(altitude), z_nadir)
        else:
            roll = float(roll_deg) if math.isfinite(roll_deg) else 0.0
            # Water-column samples, nulls of B and the law divide by zero: masked after.
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                traced = trace_unchecked(profile, self._tan_nadir,
                                         0.5 * self._config.slant_resolution)
                samples = self._samples(traced, profile, slant, grid, roll)
                out = self._resample(row, samples, slant, grid)
            result = TerrainPing(out, fallback, profile.altitude, z_nadir, samples.shadow,
                                 samples.layover, samples.beyond_dem)
        self.counts.add(result)
        return result

    __call__ = ping

    def geometry(self, n_samples: int, altitude: float, x: float, y: float, heading_deg: float,
                 z: float = math.nan) -> SampleGeometry | None:
        """Every sample's ground range, depth, depression and incidence for a ping of
        ``n_samples`` per side (the arguments of :meth:`ping`); None without a profile (no
        valid altitude for the flat fallback). Nothing is counted; for figures and checks."""
        _, slant, (profile, fallback, _) = self._prepare(n_samples, altitude, x, y,
                                                          heading_deg, z)
        if profile is None:
            return None
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            traced = trace_unchecked(profile, self._tan_nadir,
                                     0.5 * self._config.slant_resolution)
            where = traced.locate(*slant.window(0, n_samples),
                                  step=self._config.slant_resolution)
            g, seg, kind = where.ground[:, 1::2], where.segment[:, 1::2], where.kind[:, 1::2]
            d, cos_i = traced.depth_and_numerator(g, seg)
            cos_i *= slant.inv_centres
            lit = (cos_i > 0.0) & (kind == FLOOR)
            depression = np.degrees(np.arcsin(np.clip(d * slant.inv_centres, -1.0, 1.0)))
            incidence = np.degrees(np.arccos(np.clip(cos_i, -1.0, 1.0)))
        nan = np.nan
        return SampleGeometry(np.where(lit, g, nan), np.where(lit, d, nan),
                              np.where(lit, depression, nan), np.where(lit, incidence, nan),
                              kind.copy(), traced.nadir_cut.copy(), fallback, profile.altitude)

    # -- internals -------------------------------------------------------------------------

    def _prepare(self, n: int, altitude: float, x: float, y: float, heading: float, z: float
                 ) -> tuple[GroundGrid, _Slant, tuple[BeamPlaneProfile | None,
                                                      TerrainFallback | None, float]]:
        """The grid, the slant layout of ``n`` samples per side, and the ping's profile."""
        grid = self.grid_for(n)
        if self._slant is None or self._slant.edges.shape[0] != n + 1:
            self._slant = _Slant.of(n, self._config)
        return grid, self._slant, self._profile(float(altitude), float(x), float(y),
                                                float(heading), float(z), grid)

    def _profile(self, altitude: float, x: float, y: float, heading: float, z: float,
                 grid: GroundGrid) -> tuple[BeamPlaneProfile | None, TerrainFallback | None,
                                           float]:
        """The ping's profile, or the flat one at its altitude with the reason (or None)."""
        assert self._slant is not None
        r_max = float(self._slant.edges[-1])
        length = self._profile_length(grid.max_ground_range, r_max, altitude)
        fallback: TerrainFallback | None = None
        z_nadir = math.nan
        pose_ref = self.vertical_reference is VerticalReference.POSE
        if self._dem is None:
            fallback = TerrainFallback.NO_DEM
        elif not (math.isfinite(x) and math.isfinite(y) and math.isfinite(heading)):
            fallback = TerrainFallback.NO_POSE
        elif not (math.isfinite(z) if pose_ref else (math.isfinite(altitude) and altitude > 0)):
            fallback = TerrainFallback.NO_HEIGHT
        else:
            spacing = self.profile_spacing
            nodes = math.ceil(length / spacing) + 2
            profile, z_nadir = sample_profile(
                self._dem, x, y, heading, spacing, nodes, max_hole=self._max_hole,
                altitude=None if pose_ref else altitude, sonar_z=z if pose_ref else None)
            if profile is not None:
                return profile, None, z_nadir
            fallback = (TerrainFallback.OUTSIDE_DEM if not math.isfinite(z_nadir)
                        else TerrainFallback.BELOW_SEAFLOOR)
        if not (math.isfinite(altitude) and altitude > 0):
            return None, fallback, z_nadir
        return flat_profile(altitude, max(length, r_max) + 1.0), fallback, z_nadir

    def _profile_length(self, g_max: float, r_max: float, altitude: float) -> float:
        """How far out to sample the terrain (m): past the centre of the sample that straddles
        the grid's end (near the nadir a footprint can be metres long), with room for terrain
        that rises there (it meets the range farther out), never past the slant range."""
        dr = self._config.slant_resolution
        h = altitude if math.isfinite(altitude) and altitude > 0 else 0.0
        r_end = math.sqrt(g_max * g_max + h * h) + 2.0 * dr
        flat = math.sqrt(max(r_end * r_end - h * h, 0.0))
        return min(r_max, 1.25 * max(g_max, flat) + 2.0 * dr) + 2.0 * self.profile_spacing

    def _window(self, traced: TracedProfile, spacing: float, grid: GroundGrid, n: int
                ) -> tuple[int, int]:
        """Samples ``[k0, k1)`` that can reach the valid interval of either side."""
        cfg = self._config
        cut_ranges = traced.cut_range.tolist()
        r_near = min(cut_ranges)
        if not math.isfinite(r_near):
            return 0, 0
        g_max = grid.max_ground_range
        far = math.ceil(g_max / spacing) + 1
        r_far = r_near  # the grid may end before the cut
        for side, (valid, truncated) in enumerate(zip(traced.valid_nodes.tolist(),
                                                      traced.truncated.tolist(), strict=True)):
            if truncated:  # beyond the DEM's end: as far as a flat floor there would reach
                r_side = math.hypot(g_max, float(traced.depth[side, valid - 1]))
            else:
                r_side = float(traced.reach[side, min(far, valid - 1)])
            r_far = max(r_far, r_side)  # (-inf: nothing usable on that side)
        dr, r0 = cfg.slant_resolution, cfg.first_sample_range
        k0 = max(0, math.floor((r_near - r0) / dr) - 1)
        k1 = min(n, math.ceil((r_far - r0) / dr) + 2)
        return (k0, k1) if k1 > k0 else (0, 0)

    def _samples(self, traced: TracedProfile, profile: BeamPlaneProfile, slant: _Slant,
                 grid: GroundGrid, roll: float) -> _Samples:
        """Footprints, factors and masks of the worked samples of both sides."""
        n = slant.centres.shape[0]
        k0, k1 = self._window(traced, profile.spacing, grid, n)
        q = k1 - k0
        where = traced.locate(*slant.window(k0, k1), step=self._config.slant_resolution)
        g_max = grid.max_ground_range
        g_lo = np.minimum(traced.nadir_cut, g_max)[:, np.newaxis]
        edges = np.maximum(where.ground[:, 0::2], g_lo)
        np.minimum(edges, g_max, out=edges)
        # Non-decreasing whatever round-off does at a node (core.resample.Pieces needs it).
        np.maximum.accumulate(edges, axis=1, out=edges)
        g, seg, kind = where.ground[:, 1::2], where.segment[:, 1::2], where.kind[:, 1::2]
        d, cos_i = traced.depth_and_numerator(g, seg)
        inv_r = slant.inv_centres[k0:k1]
        cos_i *= inv_r
        factor = self._factor(d, g, inv_r, cos_i, roll)
        # Lit: cos i above the grazing limit's, or if lower, a margin under the flat floor's
        # at that range (a flat DEM keeps what the flat transform keeps, a nearly flat one
        # too). NaN beyond the DEM.
        grazing = profile.altitude * inv_r
        grazing -= GRAZING_MARGIN
        np.minimum(grazing, self._cos_grazing, out=grazing)
        lit = cos_i >= grazing
        floor = kind <= FLOOR  # the terrain, or its line before the cut (clipped away)
        hidden = floor > lit  # lit at grazing incidence or from behind: a shadow's fringe
        lit &= floor
        if traced.has_gaps:
            hidden |= kind == SHADOW
        layover, spanned = self._spanned_gaps(traced, lit, k0, q)
        # Undefined samples keep their factor (bin_means and the adaptive law mask them), but
        # at a null of B, which the flat transform's adaptive law learns as 0.
        defined = lit
        if self._beam_nulls:
            defined = lit & (factor < np.inf)
            np.copyto(factor, 0.0, where=~defined)
        inside = None
        shadow = spanned
        if self._adaptive is not None or hidden.any():
            inside = (g >= g_lo) & (g <= g_max)
            shadow += int(np.count_nonzero(hidden & inside))
        # The adaptive law's angle, by its own rule (NaN outside (0, 1)), as the flat transform.
        theta = (self._adaptive.incidence_deg(np.where(lit, cos_i, np.nan))
                 if self._adaptive is not None else cos_i)
        beyond = int(np.count_nonzero((kind == BEYOND) & traced.truncated[:, np.newaxis])) \
            if traced.truncated.any() else 0
        return _Samples(k0=k0, edges=edges, factor=factor, defined=defined, theta_deg=theta,
                        learn=lit & inside if inside is not None else lit, shadow=shadow,
                        layover=layover, beyond_dem=beyond)

    def _spanned_gaps(self, traced: TracedProfile, lit: np.ndarray, k0: int, q: int
                      ) -> tuple[int, int]:
        """Unlight (in place) the samples whose range interval holds a whole gap (a layover
        gap, a shadow narrower than a sample: their footprints would span the hidden ground);
        how many for layover, how many for shadow."""
        if not traced.has_gaps:
            return 0, 0
        cfg = self._config
        dr, r0 = cfg.slant_resolution, cfg.first_sample_range
        near = np.floor((traced.gap_near - r0) / dr).astype(np.intp)
        j = near - k0
        layover = traced.gap_far <= traced.gap_near
        keep = (layover | (near == np.floor((traced.gap_far - r0) / dr))) & (j >= 0) & (j < q)
        side, j, layover = traced.gap_sides[keep], j[keep], layover[keep]
        hit = lit[side, j]
        lit[side, j] = False
        return int(np.count_nonzero(hit & layover)), int(np.count_nonzero(hit & ~layover))

    def _factor(self, d: FloatArray, g: FloatArray, inv_r: FloatArray, cos_i: FloatArray,
                roll: float) -> FloatArray:
        """``(2, q)`` ``1 / (B L)``: the beam at the ray's depression (``sin phi = d / r``,
        ``cos phi = g / r``) about each side's axis, the law at the incidence on the normal
        (inf at a null)."""
        cfg = self._config
        if cfg.beam_correction:
            axes = self._level_axes if roll == 0.0 else beam_axis_coefficients(
                side_depressions(cfg.depression_deg, np.array([roll])), self._k).reshape(2, 1, 2)
            directions = np.empty((2, 2, d.shape[1]))  # (sides, cos theta and sin theta, q)
            np.multiply(d, inv_r, out=directions[:, 0])
            np.multiply(g, inv_r, out=directions[:, 1])
            factor = inverse_beam_patterns(directions, axes)[:, 0]
        else:
            factor = np.ones_like(d)
        law = fixed_part(cfg.lambertian_law)
        # sin i only for cot; from cos i, exact enough away from normal incidence (where cot's
        # 1 / L = tan i vanishes anyway).
        sin_i = np.sqrt(np.maximum(1.0 - cos_i * cos_i, 0.0)) if law == "cot" else cos_i
        inv_law = inverse_lambertian(cos_i, sin_i, law)
        if inv_law is not None:
            factor *= inv_law
        return factor

    def _resample(self, row: np.ndarray, s: _Samples, slant: _Slant,
                  grid: GroundGrid) -> np.ndarray:
        """The corrected samples spread over the grid: the ``(2m,)`` float32 row."""
        q = s.factor.shape[1]
        out = np.empty(grid.width, dtype=np.float32)
        if q == 0:
            out.fill(np.nan)
            return out
        values = _window_sides(row, s.k0, s.k0 + q)
        counted = s.defined
        if row.dtype.kind == "f":
            counted = counted & np.isfinite(values)
        values *= s.factor
        if self._adaptive is not None:
            self._adaptive.normalise_ping(values, s.theta_deg, s.learn)
        pieces = Pieces.cut(s.edges, grid.edges)
        # Only samples with a footprint on the grid matter. When all of those count, or all
        # but a few (the shadows), the cover is the footprints' span (the flat transform's
        # fast path, bin_means), less the few's footprints.
        left_out = np.nonzero(~counted & (s.edges[:, 1:] > s.edges[:, :-1]))
        if left_out[0].size > _FEW_LEFT_OUT:
            means = bin_means(values[:, np.newaxis], pieces, grid.resolution,
                              counted=counted[:, np.newaxis])
        else:
            np.copyto(values, 0.0, where=~counted)
            means = bin_means(values[:, np.newaxis], pieces, grid.resolution)
            if left_out[0].size:
                means = _without(means, pieces, s.edges, left_out, grid)
        sides_to_display(means.reshape(1, 2, -1), out=out[np.newaxis])
        return out


def _without(means: FloatArray, pieces: Pieces, edges: FloatArray,
             left_out: tuple[np.ndarray, ...], grid: GroundGrid) -> FloatArray:
    """``means`` ``(2, 1, m)`` of every footprint (the left-out ones worth 0) -> the means of
    the counted ones: each bin's cover less its overlap with the footprints ``left_out``
    (``(sides, samples)`` indices into ``edges``)."""
    side, j = left_out
    lo, hi = edges[side, j], edges[side, j + 1]
    # Each left-out footprint's length below every bin edge, summed per side: a difference
    # of these is its overlap with a bin.
    below = np.clip(grid.edges[np.newaxis] - lo[:, np.newaxis], 0.0, (hi - lo)[:, np.newaxis])
    lost = np.zeros((2, grid.edges.shape[0]))
    np.add.at(lost, side, below)
    cover = pieces.cover - np.diff(lost, axis=1)
    sums = np.nan_to_num(means[:, 0] * pieces.cover)
    with np.errstate(divide="ignore", invalid="ignore"):
        out: FloatArray = sums / cover
    out[cover <= MIN_COVER_FRACTION * grid.resolution] = np.nan
    return out[:, np.newaxis]
