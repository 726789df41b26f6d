"""A DEM-driven survey simulator: sidescan pings rendered over terrain, with the truth.

The seafloor is a function of the survey frame (``x`` along the lines, ``y`` across them,
positive to starboard; :class:`~sss_canonical_ros.sim.options.SurveyOptions`): a plane sloping
across and along track, sand waves, and a Gaussian mound that casts a shadow
(:class:`TerrainOptions`), under a textured reflectivity map or a uniform one. Each ping is
rendered in its beam plane (the vertical plane across the track; no pitch, no lever arms) by
tracing the terrain independently of the transform: the ground is cut into points every
``fine_step`` m; a point is lit when no nearer point rises above the ray to it; every lit point
echoes at its own slant range, into the sample holding it (so layover superposes), with its
reflectivity times the two-way beam pattern at its ray's depression (about each side's rolled
axis, docs/spec.md section 6.1) times the Lambertian law at its incidence on the terrain's true
3-D normal (the analytic gradient). A sample is the mean over its lit points (the flat
simulator's convention, sim/forward.py: a perfect time-varied gain and per-ground-length
normalisation), then speckle, a noise floor and quantisation as there. Ranges before the
nearest terrain and shadows hold only the noise floor.

The survey carries its DEM (:class:`~sss_canonical_ros.core.elevation.GridElevation` in the
world frame, sampled from the same function) and :func:`write_terrain_survey` writes it as a
GeoTIFF beside the bags: with the CRS of ``TerrainOptions.crs`` (the poses' frame id then) or
without one (poses in the local frame ``map``).

>>> from sss_canonical_ros.sim.options import SurveyOptions, survey_to_world
>>> opts = SurveyOptions(lines=1, pings=20, samples=256, slant_range=30.0, altitudes=(8.0,),
...                      altitude_profile="constant", seed=1)
>>> survey = simulate_terrain_survey(opts, TerrainOptions(across_slope_deg=6.0))
>>> survey.lines[0].raw.shape, survey.dem.cell_size
((20, 512), 0.25)
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import IO

import numpy as np
import yaml

from sss_canonical_ros.core.elevation import FloatArray, GridElevation
from sss_canonical_ros.core.intensity import beam_k, lambertian
from sss_canonical_ros.core.parameters import NODE_NAME
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.files import FileFormat, FileKind, write_whole
from sss_canonical_ros.io.bathymetry import write_dem_geotiff
from sss_canonical_ros.sim.forward import NOISE_FLOOR, intensity_gain, quantise_intensity
from sss_canonical_ros.sim.options import SurveyOptions, survey_to_world
from sss_canonical_ros.sim.seafloor import make_seafloor
from sss_canonical_ros.sim.survey import SurveyLine, line_altitudes, line_attitude
from sss_canonical_ros.sim.writer import (
    PARAMS_YAML,
    REFLECTIVITY_NPY,
    TRUTH_NPZ,
    WORLD_FRAME,
    check_output_dir,
    options_parameters,
    write_line_bag,
    write_text,
)

__all__ = [
    "REFLECTIVITIES",
    "TerrainOptions",
    "TerrainSurvey",
    "simulate_terrain_survey",
    "write_terrain_survey",
]

#: terrain.yaml, as ``--overwrite`` knows the one this package wrote.
TERRAIN_YAML = FileFormat(FileKind.TEXT, ("survey:",), "terrain.yaml of the terrain simulator")

#: The reflectivity maps the terrain simulator draws: the flat simulator's multi-scale texture
#: (without its raised blocks: the terrain has its own relief), or one level everywhere.
REFLECTIVITIES: tuple[str, ...] = ("textured", "uniform")
_UNIFORM_REFLECTIVITY = 0.3
_PINGS_PER_CHUNK = 32


@dataclass(frozen=True, kw_only=True)
class TerrainOptions:
    """The terrain under a simulated survey (survey frame, module docstring)."""

    depth: float = 40.0
    """Depth of the floor under line 0's first ping, m (its elevation is ``-depth``)."""
    across_slope_deg: float = 0.0
    """Slope across the track, deg, in [-30, 30]: positive rises to starboard."""
    along_slope_deg: float = 0.0
    """Slope along the track, deg, in [-30, 30]: positive rises ahead."""
    wave_amplitude: float = 0.0
    """Sand waves' amplitude (half their crest-to-trough height), m, >= 0."""
    wave_length: float = 15.0
    """Sand waves' wavelength, m, > 0."""
    wave_angle_deg: float = 0.0
    """Angle of the crests to the track, deg: 0 runs them along it (the floor undulates across
    the track), 90 across it."""
    mound_height: float = 0.0
    """Height of a Gaussian mound, m, >= 0 (0: none)."""
    mound_sigma: float = 2.0
    """Its width (the Gaussian's standard deviation), m, > 0."""
    mound_across: float = 15.0
    """Its centre's across-track position, m (starboard of line 0 positive)."""
    mound_along: float | None = None
    """Its centre's along-track position, m; None: the middle of the lines."""
    dem_resolution: float = 0.25
    """The DEM's cell, m, > 0."""
    reflectivity: str = "textured"
    """``textured`` or ``uniform``."""
    crs: str = ""
    """The world frame's CRS (``EPSG:32633``: the poses' frame id and the DEM's CRS, with the
    survey's origin in its coordinates); "": a local frame ``map`` and a DEM without CRS."""
    fine_step: float = 0.0
    """Ground step of the forward model's points, m; 0: a quarter of the slant resolution
    (at most a quarter of the map's cell)."""

    def __post_init__(self) -> None:
        for name in ("depth", "wave_length", "mound_sigma", "dem_resolution"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0 < value < math.inf):
                raise SimulationError(f"{name} must be > 0, got {value!r}")
        for name in ("across_slope_deg", "along_slope_deg"):
            if not -30.0 <= getattr(self, name) <= 30.0:
                raise SimulationError(f"{name} must be in [-30, 30], got {getattr(self, name)!r}")
        for name in ("wave_amplitude", "mound_height", "fine_step"):
            if not 0.0 <= getattr(self, name) < math.inf:
                raise SimulationError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.reflectivity not in REFLECTIVITIES:
            raise SimulationError(f"reflectivity must be one of {', '.join(REFLECTIVITIES)}, "
                                  f"got {self.reflectivity!r}")

    def replace(self, **changes: object) -> TerrainOptions:
        """A validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]  # checked


class Terrain:
    """The terrain of :class:`TerrainOptions` as a function of the survey frame."""

    def __init__(self, options: TerrainOptions, mound_along: float) -> None:
        self.o = options
        self._ta = math.tan(math.radians(options.along_slope_deg))
        self._tc = math.tan(math.radians(options.across_slope_deg))
        w = math.radians(options.wave_angle_deg)
        k = 2.0 * math.pi / options.wave_length
        self._kx, self._ky = k * math.sin(w), k * math.cos(w)
        self._mound_along = mound_along

    def elevation(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Elevation (m, up) at survey-frame points."""
        o = self.o
        z = -o.depth + self._ta * x + self._tc * y
        if o.wave_amplitude:
            z = z + o.wave_amplitude * np.sin(self._kx * x + self._ky * y)
        if o.mound_height:
            z = z + o.mound_height * self._bump(x, y)
        return np.asarray(z, dtype=np.float64)

    def gradient(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(dz/dx, dz/dy)`` at survey-frame points (along, across)."""
        o = self.o
        zx = np.full(np.shape(x), self._ta)
        zy = np.full(np.shape(x), self._tc)
        if o.wave_amplitude:
            c = o.wave_amplitude * np.cos(self._kx * x + self._ky * y)
            zx = zx + self._kx * c
            zy = zy + self._ky * c
        if o.mound_height:
            b = o.mound_height * self._bump(x, y) / (o.mound_sigma**2)
            zx = zx - b * (x - self._mound_along)
            zy = zy - b * (y - o.mound_across)
        return zx, zy

    def _bump(self, x: FloatArray, y: FloatArray) -> FloatArray:
        o = self.o
        r2 = (x - self._mound_along) ** 2 + (y - o.mound_across) ** 2
        return np.asarray(np.exp(-0.5 * r2 / o.mound_sigma**2), dtype=np.float64)


@dataclass(frozen=True)
class TerrainSurvey:
    """A simulated survey over terrain: its options, lines, truth and DEM."""

    options: SurveyOptions
    terrain_options: TerrainOptions
    terrain: Terrain
    lines: tuple[SurveyLine, ...]
    reflectivity: np.ndarray
    """``(pings, columns)`` float32 map in the survey frame (row ``p``: ping ``p``'s ``x``)."""
    y_origin: float
    """Across-track position of the map's column 0's left edge, m."""
    dem: GridElevation
    """The DEM in the world frame (east, north), sampled from the terrain at its cell centres."""

    def to_survey(self, east: FloatArray, north: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World ``(east, north)`` -> survey ``(x along, y across)`` (the inverse of
        sim.survey.survey_to_world: the rotation is its own inverse)."""
        o = self.options
        psi = math.radians(o.heading_deg)
        de = np.asarray(east, dtype=np.float64) - o.origin_east
        dn = np.asarray(north, dtype=np.float64) - o.origin_north
        return de * math.sin(psi) + dn * math.cos(psi), de * math.cos(psi) - dn * math.sin(psi)

    def reflectivity_at(self, east: FloatArray, north: FloatArray) -> FloatArray:
        """The true reflectivity at world points (the map's cell; NaN off the map)."""
        x, y = self.to_survey(east, north)
        rows, cols = self.reflectivity.shape
        row = np.floor(x / self.options.ping_spacing + 0.5)
        col = np.floor((y - self.y_origin) / self.options.map_resolution)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        value = self.reflectivity[np.where(inside, row, 0).astype(np.intp),
                                  np.where(inside, col, 0).astype(np.intp)]
        return np.where(inside, value, np.nan)

    def track(self, line: SurveyLine) -> tuple[FloatArray, FloatArray, float]:
        """World ``(east, north)`` of every ping of ``line`` and the heading (deg)."""

        o = self.options
        x = o.ping_spacing * np.arange(o.pings, dtype=np.float64)
        east, north = survey_to_world(o, x, np.full(o.pings, line.offset))
        return east, north, float(o.heading_deg) % 360.0


def _side_points(terrain: Terrain, x: FloatArray, y_track: float, side: int, g: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(P, G)`` elevation and the outward and along-track slopes of the points ``g`` m out
    on ``side`` (0 port, 1 starboard) of the pings at ``x`` ``(P, 1)``."""
    sign = 1.0 if side == 1 else -1.0
    y = y_track + sign * g
    xx = np.broadcast_to(x, (x.shape[0], g.shape[0]))
    yy = np.broadcast_to(y, xx.shape)
    zx, zy = terrain.gradient(xx, yy)
    return terrain.elevation(xx, yy), sign * zy, zx


def _render_side(z: FloatArray, outward: FloatArray, along: FloatArray, refl: FloatArray,
                 g: FloatArray, sonar_z: FloatArray, n: int, dr: float, depression: FloatArray,
                 k: float, law: str) -> FloatArray:
    """``(P, n)`` mean echo of every slant sample of one side (0 where nothing is lit)."""
    d = sonar_z - z  # (P, G)
    r = np.hypot(g, d)
    tangent = d / g
    lit = tangent <= np.minimum.accumulate(tangent, axis=1)
    norm = np.sqrt(1.0 + outward * outward + along * along)
    cos_i = (d + g * outward) / (r * norm)
    lit &= cos_i > 0
    sin_i = np.sqrt(np.maximum(1.0 - cos_i * cos_i, 0.0))
    # The two-way beam B = (sin x / x)^4, x = k sin(phi - phi0), each ping about its own axis
    # (core/intensity.py's beam_pattern, per row).
    phi0 = np.radians(depression)[:, np.newaxis]
    x = k * ((d / r) * np.cos(phi0) - (g / r) * np.sin(phi0))
    beam = np.sinc(x / np.pi) ** 4
    echo = refl * beam * lambertian(cos_i, sin_i, law)
    sample = np.floor(r / dr).astype(np.intp)
    use = lit & (sample < n)
    pings = d.shape[0]
    flat = (sample + n * np.arange(pings)[:, np.newaxis])[use]
    sums = np.bincount(flat, weights=echo[use], minlength=pings * n)
    counts = np.bincount(flat, minlength=pings * n)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)
    return mean.reshape(pings, n)


def _render_line(survey: TerrainSurvey, line: int, rng: np.random.Generator,
                 progress: Callable[[int], None] | None) -> SurveyLine:
    opts, terrain = survey.options, survey.terrain
    n, dr = opts.samples, opts.slant_resolution
    step = survey.terrain_options.fine_step or min(dr, opts.map_resolution) / 4.0
    g: FloatArray = (np.arange(math.ceil(opts.slant_range / step), dtype=np.float64)
                     + 0.5) * step  # (G,)
    offset = opts.line_offsets[line]
    altitude = line_altitudes(opts, line)
    roll, pitch = line_attitude(opts, line)
    k = beam_k(opts.beam_width_deg)
    gain = intensity_gain(opts)
    raw = np.empty((opts.pings, 2 * n), dtype=opts.sample_dtype)
    res = opts.map_resolution
    for lo in range(0, opts.pings, _PINGS_PER_CHUNK):
        hi = min(lo + _PINGS_PER_CHUNK, opts.pings)
        x = (opts.ping_spacing * np.arange(lo, hi, dtype=np.float64))[:, np.newaxis]
        nadir = terrain.elevation(x[:, 0], np.full(hi - lo, offset))
        sonar_z = (nadir + altitude[lo:hi])[:, np.newaxis]
        sides = np.empty((hi - lo, 2, n))
        for side in (0, 1):
            z, outward, along = _side_points(terrain, x, offset, side, g)
            y = offset + (1.0 if side else -1.0) * g
            col = np.clip(((y - survey.y_origin) / res).astype(np.intp), 0,
                          survey.reflectivity.shape[1] - 1)
            refl = survey.reflectivity[lo:hi][:, col]
            depression = opts.depression_deg + (roll[lo:hi] if side else -roll[lo:hi])
            sides[:, side] = gain * _render_side(z, outward, along, refl, g, sonar_z, n, dr,
                                                 depression, k, opts.law)
        if opts.speckle_looks > 0:
            sides *= rng.gamma(opts.speckle_looks, 1.0 / opts.speckle_looks, size=sides.shape)
        sides += rng.exponential(NOISE_FLOOR, size=sides.shape)
        display = np.concatenate([sides[:, 0, ::-1], sides[:, 1]], axis=1)
        raw[lo:hi] = quantise_intensity(display, opts)
        if progress is not None:
            progress(hi - lo)
    interval = round(opts.ping_interval * 1e9)
    start = round(opts.start_time * 1e9) + line * (opts.pings * interval + round(120e9))
    stamps = start + interval * np.arange(opts.pings, dtype=np.int64)
    return SurveyLine(line, offset, raw, altitude, stamps, dr, roll, pitch)


def _dem(options: SurveyOptions, t: TerrainOptions, terrain: Terrain) -> GridElevation:
    """The DEM over every line's swath and some, in the world frame."""

    reach = options.slant_range + 10 * t.dem_resolution
    xs = np.array([-reach, options.pings * options.ping_spacing + reach])
    ys = np.array([-reach, options.line_offsets[-1] + reach])
    corners = survey_to_world(options, np.repeat(xs, 2), np.tile(ys, 2))
    cell = t.dem_resolution
    west, east = math.floor(corners[0].min() / cell) * cell, corners[0].max()
    south, north = corners[1].min(), math.ceil(corners[1].max() / cell) * cell
    psi = math.radians(options.heading_deg)

    def elevation(e: FloatArray, n: FloatArray) -> FloatArray:
        de, dn = e - options.origin_east, n - options.origin_north
        return terrain.elevation(de * math.sin(psi) + dn * math.cos(psi),
                                 de * math.cos(psi) - dn * math.sin(psi))

    return GridElevation.from_function(elevation, (west, south, east, north), cell)


def simulate_terrain_survey(options: SurveyOptions, terrain: TerrainOptions,
                            progress: Callable[[int], None] | None = None) -> TerrainSurvey:
    """Render every line of ``options`` over ``terrain`` (deterministic for the seed).

    ``progress(pings)`` is called as pings are rendered.
    """
    reach = 2 * options.slant_range
    cells = ((options.pings * options.ping_spacing + reach)
             * (options.line_offsets[-1] + reach) / terrain.dem_resolution**2)
    if cells > 5e7:
        raise SimulationError(f"a DEM of {terrain.dem_resolution:g} m over this survey would "
                              f"hold {cells:.3g} cells; coarsen dem_resolution")
    seeds = np.random.SeedSequence(options.seed).spawn(2 + options.lines)
    res = options.map_resolution
    pad = int(math.ceil(options.slant_range / res)) + 2
    y_min = -pad * res
    y_max = options.line_offsets[-1] + pad * res
    if terrain.reflectivity == "textured":
        refl = make_seafloor(options.pings, y_min, y_max, options.ping_spacing, res, 0,
                             np.random.default_rng(seeds[0])).reflectivity
    else:
        cols = int(np.ceil((y_max - y_min) / res)) + 1
        refl = np.full((options.pings, cols), _UNIFORM_REFLECTIVITY, dtype=np.float32)
    along = (terrain.mound_along if terrain.mound_along is not None
             else 0.5 * options.pings * options.ping_spacing)
    shape = Terrain(terrain, along)
    survey = TerrainSurvey(options, terrain, shape, (), refl, y_min,
                           _dem(options, terrain, shape))
    lines = tuple(_render_line(survey, i, np.random.default_rng(seeds[2 + i]), progress)
                  for i in range(options.lines))
    return dataclasses.replace(survey, lines=lines)


def write_terrain_survey(survey: TerrainSurvey, out_dir: str | Path, *,
                         overwrite: bool = False,
                         progress: Callable[[int], None] | None = None) -> Path:
    """Write ``survey`` into ``out_dir``: ``bags/line_<i>`` (as sim/writer.py writes them, the
    poses' frame ``TerrainOptions.crs`` or ``map``), ``dem.tif`` (the DEM as a GeoTIFF, with
    that CRS or none), ``truth/line_<i>.npz`` (the track), ``reflectivity.npy``,
    ``params.yaml`` (the node's parameters for the sonar) and ``terrain.yaml`` (the options).
    Refuses a non-empty folder unless ``overwrite``."""

    out = Path(out_dir)
    check_output_dir(out, overwrite)
    (out / "bags").mkdir(parents=True, exist_ok=True)
    (out / "truth").mkdir(exist_ok=True)
    frame = survey.terrain_options.crs or WORLD_FRAME
    for line in survey.lines:
        east, north, heading = survey.track(line)
        write_line_bag(out / "bags" / f"line_{line.index}", line, survey.options.encoding,
                       (east, north, heading), overwrite=overwrite, progress=progress,
                       frame=frame)
        truth: dict[str, FloatArray] = {
            "stamps_ns": line.stamps_ns, "east": east, "north": north,
            "heading_deg": np.full(len(east), heading), "altitude": line.altitudes}
        write_whole(out / "truth" / f"line_{line.index}.npz", partial(_savez, arrays=truth),
                    TRUTH_NPZ, overwrite, error=SimulationError)
    write_dem_geotiff(out / "dem.tif", survey.dem, survey.terrain_options.crs,
                      overwrite=overwrite)
    write_whole(out / "reflectivity.npy", lambda f: np.save(f, survey.reflectivity),
                REFLECTIVITY_NPY, overwrite, error=SimulationError)
    params = {NODE_NAME: {"ros__parameters": _parameters(survey)}}
    write_text(out / "params.yaml", yaml.safe_dump(params, sort_keys=False), PARAMS_YAML,
               overwrite)
    meta = {"survey": _plain(dataclasses.asdict(survey.options)),
            "terrain": _plain(dataclasses.asdict(survey.terrain_options)),
            "dem": {"file": "dem.tif", "crs": survey.terrain_options.crs,
                    "bounds": list(survey.dem.bounds), "cell": survey.dem.cell_size}}
    write_text(out / "terrain.yaml", yaml.safe_dump(meta, sort_keys=False), TERRAIN_YAML,
               overwrite)
    return out


def _parameters(survey: TerrainSurvey) -> dict[str, object]:

    return dict(options_parameters(survey.options))


def _savez(f: IO[bytes], arrays: dict[str, FloatArray]) -> None:
    np.savez(f, **arrays)  # type: ignore[arg-type]  # numpy's stub types allow_pickle


def _plain(value: object) -> object:
    """YAML-safe: tuples as lists, enums as their values."""
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
