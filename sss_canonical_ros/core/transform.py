"""The canonical transform: ``canonicalize()``, the streaming ``CanonicalTransform``, its stages.

Shapes: a display row is ``(2n,)`` (port far..near, then starboard near..far); a chunk of N
consecutive pings is ``(N, 2n)`` (core/chunks.py). Internally each ping is split into
``(N, 2, n)`` sides running near to far, with side 0 port and side 1 starboard, which share one
geometry (the ping's altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.adaptive import ADAPTIVE, AngularResponse, fixed_part
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.geometry import (
    GroundGrid,
    SlantGeometry,
    make_ground_grid,
)
from sss_canonical_ros.core.intensity import (
    beam_axis_coefficients,
    beam_k,
    inverse_beam_patterns,
    inverse_lambertian,
    side_depressions,
)
from sss_canonical_ros.core.resample import Pieces, bin_means
from sss_canonical_ros.errors import GridError

__all__ = [
    "CanonicalTransform",
    "Stages",
    "canonicalize",
    "display_to_sides",
    "ground_grid_for",
    "sides_to_display",
]

_ACCEPTED_KINDS = "uint8, uint16, float32 or float64 (any real integer or float type)"
# Samples per block of a chunk's pings transformed together, so that intermediates stay in
# cache-sized blocks.
_BLOCK_SAMPLES = 1 << 16


@dataclass(frozen=True)
class Stages:
    """The transform's intermediate results for a chunk, display order, float32.

    ``beam_corrected`` and ``angle_corrected`` are in slant range ``(N, 2n)``, NaN for water-column
    samples; ``canonical`` is the final ``(N, 2m)`` ground-range output.
    """

    beam_corrected: np.ndarray
    angle_corrected: np.ndarray
    canonical: np.ndarray


@dataclass(frozen=True)
class _Geometry:
    """Per-ping geometry for a chunk's altitudes: everything that does not depend on intensity.

    Per-sample arrays are ``(N, 1, k1 - k0)`` over the worked window of samples, so they
    broadcast over the two sides; with a roll the beam terms (``factor``, ``defined``,
    ``inv_beam``) are ``(N, 2, k1 - k0)``, one beam pattern per side.
    """

    factor: np.ndarray  # 1 / (B L) (or 1 / L) where that is defined on the seafloor, else 0
    defined: np.ndarray | None  # bool: seafloor with a finite B L (nadir zone included); None: all
    seafloor: np.ndarray | None  # bool: the sample centre lies beyond the altitude; None: all
    inv_beam: np.ndarray  # 1 / B(phi), inf at a null (1 without beam correction)
    pieces: Pieces  # the footprints, clipped to [g_min, g_max], cut at the bin edges


@dataclass(frozen=True)
class _Footing:
    """The part of a chunk's geometry that depends on the altitudes only (not on the roll).

    Per-sample arrays are ``(N, k1 - k0)``, ``directions`` ``(N, 2, k1 - k0)``.
    """

    directions: np.ndarray  # (N, 2, k1 - k0): cos_theta, sin_theta (the beam's matrix product)
    inv_law: np.ndarray | None  # 1 / L(theta), None for the law "none"
    seafloor: np.ndarray  # bool: the sample centre lies beyond the altitude
    water: bool  # some water-column sample could reach the valid interval: masks needed
    pieces: Pieces


def display_to_sides(rows: np.ndarray, dtype: np.dtype | None = None) -> np.ndarray:
    """``(N, 2n)`` display rows -> ``(N, 2, n)`` sides near to far (port, starboard), a copy."""
    n_pings, width = rows.shape
    n = width // 2
    sides = np.empty((n_pings, 2, n), dtype=dtype or rows.dtype)
    sides[:, 0] = rows[:, n - 1 :: -1] if n else rows[:, :0]
    sides[:, 1] = rows[:, n:]
    return sides


def sides_to_display(sides: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``(N, 2, m)`` sides near to far -> ``(N, 2m)`` display rows (port reversed first)."""
    n_pings, _, m = sides.shape
    if out is None:
        out = np.empty((n_pings, 2 * m), dtype=sides.dtype)
    out[:, :m] = sides[:, 0, ::-1]
    out[:, m:] = sides[:, 1]
    return out


def _as_pings(raw: object) -> tuple[np.ndarray, bool]:
    arr = np.asarray(raw)
    if arr.dtype.kind not in "uif":
        raise ValueError(f"raw pings must be {_ACCEPTED_KINDS}, got dtype {arr.dtype}")
    if arr.ndim not in (1, 2):
        raise ValueError(
            f"raw must be one display row (2n,) or a chunk (N, 2n), got shape {arr.shape}"
        )
    single = arr.ndim == 1
    rows = arr[np.newaxis] if single else arr
    if rows.shape[0] == 0 or rows.shape[1] == 0:
        raise ValueError(f"raw must hold at least one ping of 2n > 0 samples, got {arr.shape}")
    if rows.shape[1] % 2:
        raise ValueError(
            f"a display row holds port then starboard, so its width must be even (2n), "
            f"got {rows.shape[1]}"
        )
    return rows, single


def _as_altitudes(altitude: object, n_pings: int) -> np.ndarray:
    alt = np.asarray(altitude, dtype=np.float64) if not _is_bad_type(altitude) else None
    if alt is None:
        raise ValueError(f"altitude must be a number or an (N,) array, got {altitude!r}")
    if alt.ndim == 0:
        return np.full(n_pings, float(alt))
    alt = alt.reshape(-1) if alt.ndim == 1 else alt
    if alt.ndim != 1 or alt.shape[0] != n_pings:
        raise ValueError(
            f"altitude must be a scalar or one value per ping ({n_pings},), got shape {alt.shape}"
        )
    return alt


def _as_rolls(roll: object, n_pings: int) -> np.ndarray | None:
    """``(N,)`` roll in degrees, or None when every ping is level (0 or unknown: NaN)."""
    if roll is None:
        return None
    if isinstance(roll, (float, int, np.floating, np.integer)) and not isinstance(roll, bool):
        # One ping's roll, the node's case: no array work for a level ping.
        r0 = float(roll)
        if not math.isfinite(r0) or r0 == 0.0:
            return None
        return np.array([r0]) if n_pings == 1 else np.full(n_pings, r0)
    if _is_bad_type(roll):
        raise ValueError(f"roll must be a number or an (N,) array of degrees, got {roll!r}")
    r = np.asarray(roll, dtype=np.float64)
    if r.ndim == 0:
        r = np.full(n_pings, float(r))
    if r.ndim != 1 or r.shape[0] != n_pings:
        raise ValueError(
            f"roll must be a scalar or one value per ping ({n_pings},), got shape {r.shape}"
        )
    r = np.where(np.isfinite(r), r, 0.0)  # no attitude: the level model
    return r if r.any() else None


def _is_bad_type(altitude: object) -> bool:
    try:
        kind = np.asarray(altitude).dtype.kind
    except (TypeError, ValueError):
        return True
    return kind not in "uif"


class CanonicalTransform:
    """Streaming canonical transform: call it once per ping (or per chunk).

    The ground grid is fixed on the first call (``max_ground_range`` 0 takes ``r0 + n*dr`` of
    that ping) and stays fixed. The slant layout per sample count and the geometry of the last
    altitude are cached, so a run of pings at one altitude costs only the intensity work. Only
    the samples whose footprints can reach the grid's valid part are worked on: the nadir zone
    and slant ranges beyond the grid are skipped before any per-sample work.

    >>> t = CanonicalTransform(CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05,
    ...                                        lambertian_law="cos2"))
    >>> raw_row = np.full(2 * 1000, 500, dtype=np.uint16)    # 2 x 1000 samples, 30 m a side
    >>> row = t(raw_row, 6.0)               # (2n,) -> (2m,) float32, altitude 6 m
    >>> row.shape, row.dtype
    ((1200,), dtype('float32'))
    >>> rolled = t(raw_row, 6.0, roll=2.5)  # the vehicle's roll, deg (docs/spec.md 6.1)
    >>> def mirrored(r):                    # port (far to near) is starboard reversed
    ...     return bool(np.allclose(r[:600][::-1], r[600:], equal_nan=True))
    >>> mirrored(row), mirrored(rolled)     # level: both sides alike; rolled: each its beam
    (True, False)

    With a roll (REP 103, positive lowers starboard) the beam pattern is taken per side about
    ``depression_deg - roll`` (port) and ``depression_deg + roll`` (starboard); the incidence,
    the footprints and the Lambertian law are the level floor's. No roll, 0 or NaN: level.
    """

    def __init__(self, config: CanonicalConfig, grid: GroundGrid | None = None) -> None:
        if not isinstance(config, CanonicalConfig):
            raise TypeError(f"config must be a CanonicalConfig, got {type(config).__name__}")
        self._config = config
        self._k = beam_k(config.beam_width_deg)
        self._level_axis = beam_axis_coefficients(np.array([[config.depression_deg]]), self._k)
        self._tan_nadir = math.tan(math.radians(config.nadir_angle_deg))
        self._cos_nadir = math.cos(math.radians(config.nadir_angle_deg))
        self._beam_nulls = config.beam_correction and self._k >= math.pi
        self._grid = grid
        if grid is None and config.max_ground_range > 0:
            self._grid = make_ground_grid(config.ground_resolution, config.max_ground_range)
        self._grid_edges = self._grid.edges if self._grid is not None else None
        self._slant: _SlantCache | None = None
        self._cached_key: tuple[float, int, int, bool, float] | None = None
        self._cached_geometry: _Geometry | None = None
        self._footing_key: tuple[float, int, int] | None = None
        self._cached_footing: _Footing | None = None
        # The adaptive law's learnt angular response (core/adaptive.py), carried across pings.
        self._adaptive = (
            AngularResponse(int(config.adaptive_window), config.nadir_angle_deg)
            if config.lambertian_law == ADAPTIVE else None
        )

    @property
    def config(self) -> CanonicalConfig:
        """The configuration this transform runs with."""
        return self._config

    @property
    def grid(self) -> GroundGrid | None:
        """The fixed ground grid, or None before the first ping when it is automatic."""
        return self._grid

    def grid_for(self, n_samples: int) -> GroundGrid:
        """The grid, fixing it from ``n_samples`` per side if it is not fixed yet.

        GridError when that grid would be too large: the grid then stays unfixed, so the next
        ping (of a sane size) can fix it.
        """
        if self._grid is None:
            self._grid = ground_grid_for(self._config, n_samples)
            self._grid_edges = self._grid.edges
        return self._grid

    def __call__(self, raw: object, altitude: object, roll: object = None) -> np.ndarray:
        """Canonical row(s), float32: ``(2n,) -> (2m,)`` or ``(N, 2n) -> (N, 2m)``.

        ``roll`` (deg): None (level), a scalar, or ``(N,)`` per ping; NaN is level.
        """
        rows, single = _as_pings(raw)
        alts = _as_altitudes(altitude, rows.shape[0])
        rolls = _as_rolls(roll, rows.shape[0])
        out = self._run(rows, alts, stages=False, rolls=rolls)[0]
        return out[0] if single else out

    def stages(self, raw: object, altitude: object, roll: object = None) -> Stages:
        """All stages for a ping or chunk (always chunk-shaped, ``(N, ...)``)."""
        rows, _ = _as_pings(raw)
        alts = _as_altitudes(altitude, rows.shape[0])
        rolls = _as_rolls(roll, rows.shape[0])
        canonical, beam, angle = self._run(rows, alts, stages=True, rolls=rolls)
        assert beam is not None and angle is not None  # stages=True fills them
        return Stages(beam_corrected=beam, angle_corrected=angle, canonical=canonical)

    # -- internals -------------------------------------------------------------------------

    def _slant_for(self, n: int) -> _SlantCache:
        if self._slant is None or self._slant.n_samples != n:
            cfg = self._config
            layout = SlantGeometry(n, cfg.slant_resolution, cfg.first_sample_range)
            self._slant = _SlantCache(layout)
            self._cached_key = None
            self._cached_geometry = None
            self._footing_key = None
            self._cached_footing = None
        return self._slant

    def _window(self, alts: np.ndarray, n: int) -> tuple[int, int]:
        """Samples ``[k0, k1)`` that can reach the grid's valid part for every altitude given.

        Below ``k0`` every footprint ends inside the nadir zone (``r <= h / cos(theta0)``);
        from ``k1`` on every footprint starts beyond the grid. Both keep a one-sample margin.
        """
        if alts.shape[0] == 1:  # one ping: plain floats cost less than numpy calls
            low = high = float(alts[0])
            if not (math.isfinite(low) and low > 0):
                return 0, n
        else:
            good = alts[np.isfinite(alts) & (alts > 0)]
            if good.size == 0:
                return 0, n
            low, high = float(good.min()), float(good.max())
        cfg = self._config
        dr, r0 = cfg.slant_resolution, cfg.first_sample_range
        r_near = low / self._cos_nadir
        k0 = max(0, math.floor((r_near - r0) / dr) - 1)
        assert self._grid is not None  # fixed by grid_for before any window
        far = self._grid.max_ground_range
        r_far = math.sqrt(far * far + high * high)
        k1 = min(n, math.ceil((r_far - r0) / dr) + 2)
        return (k0, k1) if k1 > k0 else (0, n)

    def _run(
        self, rows: np.ndarray, alts: np.ndarray, stages: bool, rolls: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        n_pings, width = rows.shape
        n = width // 2
        grid = self.grid_for(n)
        slant = self._slant_for(n)
        out = np.empty((n_pings, grid.width), dtype=np.float32)
        beam = np.full((n_pings, width), np.nan, dtype=np.float32) if stages else None
        angle = np.full((n_pings, width), np.nan, dtype=np.float32) if stages else None
        block = max(1, _BLOCK_SAMPLES // width)
        integer = rows.dtype.kind in "ui"
        for lo in range(0, n_pings, block):
            hi = min(lo + block, n_pings)
            a = alts[lo:hi]
            k0, k1 = (0, n) if stages else self._window(a, n)
            sides = _window_sides(rows[lo:hi], k0, k1)
            r = rolls[lo:hi] if rolls is not None else None
            geo = self._geometry(a, slant, k0, k1, masks=stages, rolls=r)
            counted = geo.defined
            if not integer:
                finite = np.isfinite(sides)
                if not finite.all():
                    # Non-finite samples carry no weight: per-side masks for this block.
                    counted = finite if counted is None else finite & counted
            # The factor multiplies the samples, not the piece weights: with a roll it has a
            # row per side, and the weights would then be gathered per side at every bin.
            # The stages keep the samples for the beam-corrected image: a copy then.
            corrected = self._corrected(sides, geo, in_place=not stages)
            if self._adaptive is not None:
                corrected = self._adaptive.normalise(
                    corrected, a, slant.centres[k0:k1], grid.max_ground_range)
            means = bin_means(corrected, geo.pieces, grid.resolution, counted=counted)
            sides_to_display(means, out=out[lo:hi])
            if stages:
                assert beam is not None and angle is not None
                good = (np.isfinite(a) & (a > 0))[:, None, None]
                seafloor = good & geo.seafloor
                with np.errstate(invalid="ignore", over="ignore"):
                    by_beam = np.where(seafloor & (geo.inv_beam < np.inf),
                                       sides * geo.inv_beam, np.nan)
                sides_to_display(by_beam, out=beam[lo:hi])
                sides_to_display(np.where(good & geo.defined, corrected, np.nan),
                                 out=angle[lo:hi])
        return out, beam, angle

    def _corrected(self, sides: np.ndarray, geo: _Geometry, in_place: bool = False
                   ) -> np.ndarray:
        """``(N, 2, n)`` slant-range intensity corrected for beam and incidence angle
        (``sides`` itself with ``in_place``)."""
        corrected: np.ndarray = np.multiply(sides, geo.factor, out=sides if in_place else None)
        return corrected

    def _geometry(
        self, alts: np.ndarray, slant: _SlantCache, k0: int, k1: int, masks: bool = False,
        rolls: np.ndarray | None = None,
    ) -> _Geometry:
        # One altitude repeated (a held altitude) is worth caching; its footing (footprints,
        # angles, law) also when the roll changes from ping to ping.
        if alts.shape[0] == 1:
            roll = float(rolls[0]) if rolls is not None else 0.0
            key = (float(alts[0]), k0, k1, masks, roll)
            if self._cached_geometry is not None and self._cached_key == key:
                return self._cached_geometry
            footing_key = key[:3]
            if self._cached_footing is None or self._footing_key != footing_key:
                self._cached_footing = self._footing(alts, slant, k0, k1)
                self._footing_key = footing_key
            geo = self._beam_geometry(self._cached_footing, masks, rolls if roll else None)
            self._cached_key, self._cached_geometry = key, geo
            return geo
        return self._beam_geometry(self._footing(alts, slant, k0, k1), masks, rolls)

    def _footing(self, alts: np.ndarray, slant: _SlantCache, k0: int, k1: int) -> _Footing:
        """The altitude-only part of the geometry of samples ``[k0, k1)``."""
        cfg = self._config
        # Non-finite or non-positive altitude: an empty valid interval, so the row comes out NaN.
        good = (np.isfinite(alts) & (alts > 0))[:, np.newaxis]
        h = np.where(good, alts[:, np.newaxis], 1.0)  # (N, 1)
        h2 = h * h

        # Footprints clipped to the valid interval [g_min, g_max]: g_max is G(r0 + n*dr) or the
        # grid's end, whichever is nearer.
        g_hi = np.sqrt(np.maximum(slant.max_range2 - h2, 0.0))
        assert self._grid is not None and self._grid_edges is not None
        np.minimum(g_hi, self._grid.max_ground_range, out=g_hi)
        g_lo = np.where(good, np.minimum(h * self._tan_nadir, g_hi), g_hi)
        foot = np.maximum(slant.edges2[k0 : k1 + 1] - h2, 0.0)
        np.sqrt(foot, out=foot)  # G at every sample edge, (N, k1 - k0 + 1)
        np.maximum(foot, g_lo, out=foot)
        np.minimum(foot, g_hi, out=foot)

        centres = slant.centres[k0:k1]
        inv_centres = slant.inv_centres[k0:k1]
        directions = np.empty((h.shape[0], 2, k1 - k0))
        cos_t, sin_t = directions[:, 0], directions[:, 1]
        np.multiply(h, inv_centres, out=cos_t)
        np.subtract(slant.centres2[k0:k1], h2, out=sin_t)
        np.maximum(sin_t, 0.0, out=sin_t)
        np.sqrt(sin_t, out=sin_t)
        sin_t *= inv_centres
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv_law = inverse_lambertian(cos_t, sin_t, fixed_part(cfg.lambertian_law))
        # Water column (r <= h) covers no seafloor. The masks are only built where they can
        # matter: B has a null only if k >= pi (x = k sin(phi - phi0)), L has none on the
        # floor, and a water-column sample ends at a slant range below h + dr/2, so its
        # footprint clipped at g_min is empty unless G(h + dr/2) > g_min.
        dr = cfg.slant_resolution
        water = bool(((centres[0] <= h) & (dr * (h + 0.25 * dr) > g_lo * g_lo)).any())
        return _Footing(directions=directions, inv_law=inv_law, seafloor=centres > h,
                        water=water, pieces=Pieces.cut(foot, self._grid_edges))

    def _beam_geometry(self, footing: _Footing, masks: bool,
                       rolls: np.ndarray | None) -> _Geometry:
        """The footing with the beam pattern: one for both sides when level (``rolls`` None),
        else one per side about the rolled beam axes (docs/spec.md section 6.1)."""
        cfg = self._config
        inv_law = footing.inv_law
        law = None if inv_law is None else inv_law[:, np.newaxis]  # (N, 1, n): both sides
        # factor = 1 / (B L): a null of B or L (an infinite factor) cannot be divided out.
        # 1 / B alone is only wanted for the stages (masks): otherwise the factor takes its place.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if not cfg.beam_correction:
                inv_beam = None
            else:
                axes = (self._level_axis if rolls is None else
                        beam_axis_coefficients(side_depressions(cfg.depression_deg, rolls),
                                               self._k))
                inv_beam = inverse_beam_patterns(footing.directions, axes)  # (N, 1 or 2, n)
            if inv_beam is None:
                factor = np.ones_like(footing.directions[:, :1]) if law is None else law.copy()
            elif law is None:
                factor = inv_beam.copy() if masks else inv_beam
            else:
                factor = np.multiply(inv_beam, law, out=None if masks else inv_beam)
        if inv_beam is None:
            inv_beam = np.ones_like(footing.directions[:, :1])
        seafloor = footing.seafloor[:, np.newaxis]
        if masks or self._beam_nulls or footing.water:
            defined = seafloor & (factor < np.inf) if self._beam_nulls else seafloor
            np.copyto(factor, 0.0, where=~defined)
            return _Geometry(factor=factor, defined=defined, seafloor=seafloor,
                             inv_beam=inv_beam, pieces=footing.pieces)
        # Every sample is seafloor with a finite factor.
        return _Geometry(factor=factor, defined=None, seafloor=None, inv_beam=inv_beam,
                         pieces=footing.pieces)


def ground_grid_for(config: CanonicalConfig, n_samples: int) -> GroundGrid:
    """The grid ``config`` gives pings of ``n_samples`` per side (docs/spec.md section 1).

    GridError, saying which ping and which parameters, when it exceeds
    :data:`~sss_canonical_ros.core.config.MAX_BINS_PER_SIDE` bins per side.

    >>> cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.0001)
    >>> ground_grid_for(cfg, 4096)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    sss_canonical_ros.errors.GridError: pings of 2 x 4096 samples span 122.88 m of slant range: ...
    """
    if config.max_ground_range > 0:
        return make_ground_grid(config.ground_resolution, config.max_ground_range)
    slant = SlantGeometry(n_samples, config.slant_resolution, config.first_sample_range)
    try:
        return make_ground_grid(config.ground_resolution, slant.max_range)
    except GridError as e:
        raise GridError(
            f"pings of 2 x {n_samples} samples span {slant.max_range:g} m of slant range: {e}; "
            f"refused (set max_ground_range, or a coarser ground_resolution)"
        ) from None


class _SlantCache:
    """Per-sample constants of one slant layout, computed once per sample count."""

    def __init__(self, slant: SlantGeometry) -> None:
        self.n_samples = slant.n_samples
        self.centres = slant.centres
        self.centres2 = self.centres * self.centres
        self.inv_centres = 1.0 / self.centres
        edges = slant.edges
        self.edges2 = edges * edges
        self.max_range2 = float(self.edges2[-1])


def _window_sides(rows: np.ndarray, k0: int, k1: int) -> np.ndarray:
    """``(N, 2n)`` display rows -> ``(N, 2, k1 - k0)`` float64 samples ``k0..k1-1`` near to far."""
    n = rows.shape[1] // 2
    sides = np.empty((rows.shape[0], 2, k1 - k0))
    # Port sample j sits at display column n - 1 - j.
    sides[:, 0] = rows[:, n - 1 - k0 : (n - 1 - k1 if k1 < n else None) : -1]
    sides[:, 1] = rows[:, n + k0 : n + k1]
    return sides


def canonicalize(
    raw: object, altitude: object, config: CanonicalConfig, roll: object = None
) -> np.ndarray:
    """Canonical representation of one display row ``(2n,)`` or a chunk ``(N, 2n)``.

    ``altitude`` is a scalar or ``(N,)`` (m above the seafloor); ``roll`` (deg, REP 103) None,
    a scalar or ``(N,)`` tilts each side's beam pattern (docs/spec.md section 6.1). Returns
    float32 ``(2m,)`` or ``(N, 2m)`` in display order, NaN where no data; a non-finite or
    non-positive altitude gives an all-NaN row. With ``max_ground_range`` 0 the grid spans
    ``r0 + n*dr``.
    """
    return CanonicalTransform(config)(raw, altitude, roll)
