"""SurveyOptions: everything that defines a simulated survey, validated, deterministic per seed."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.config import FIXED_LAWS
from sss_canonical_ros.core.enums import Law
from sss_canonical_ros.errors import SimulationError

__all__ = ["ALTITUDE_PROFILES", "ENCODINGS", "SurveyOptions", "survey_to_world"]

#: How each line's altitude varies along the track.
ALTITUDE_PROFILES: tuple[str, ...] = ("constant", "sine", "ramp")

#: Raw ping encodings the simulator can write, and their full-scale value (1.0 for float).
ENCODINGS: dict[str, float] = {"mono8": 255.0, "mono16": 65535.0, "32FC1": 1.0}


@dataclass(frozen=True, kw_only=True)
class SurveyOptions:
    """A flat-seafloor survey: parallel lines, all on one heading, starboard towards +y.

    In the survey's own frame ``x`` runs along the lines and ``y`` across them, positive to
    starboard. Line ``i`` runs at across-track offset ``i * line_spacing`` (snapped to the map
    grid), at base altitude ``altitudes[i]`` varied by ``altitude_profile``. Every line pings at
    the same along-track positions (ping ``p`` at ``x = p * ping_spacing``), so ping ``p`` of
    every line sees the same row of the reflectivity map.

    In the world (ENU, docs/spec.md section 6.1) the lines head ``heading_deg`` (clockwise from
    north) from ``(origin_east, origin_north)``, the first ping of line 0: a point ``(x, y)``
    lies at ``origin + x (sin psi, cos psi) + y (cos psi, -sin psi)``. The vehicle rolls and
    pitches sinusoidally (``roll_amplitude_deg`` over ``roll_period_s``, likewise pitch, each
    line with its own phase); the roll tilts each side's beam in the forward model (depression
    ``- roll`` port, ``+ roll`` starboard), the pitch is recorded in the pose only.
    """

    lines: int = 3
    """Number of parallel survey lines (>= 1; pairs need >= 2)."""
    pings: int = 2000
    """Pings per line (>= 2)."""
    samples: int = 2048
    """Samples per side (the ping is ``2 * samples`` wide)."""
    slant_range: float = 60.0
    """Slant range per side, m: ``slant_resolution = slant_range / samples``."""
    line_spacing: float = 30.0
    """Across-track distance between neighbouring lines, m."""
    altitudes: tuple[float, ...] | None = None
    """Base altitude of each line, m; None spreads them from 6 m to 14 m."""
    altitude_profile: str = "sine"
    """constant, sine (one period over the line, phase shifted per line) or ramp."""
    altitude_amplitude: float = 1.0
    """Peak deviation from the base altitude for sine and ramp, m."""
    law: Law = Law.COS2
    """Lambertian law of the seafloor's backscatter: none, cos, cos2 or cot (a name is
    taken too and made the :class:`~sss_canonical_ros.core.enums.Law`)."""
    beam_width_deg: float = 60.0
    """One-way -3 dB vertical beam width, degrees."""
    depression_deg: float = 30.0
    """Depression of the beam axis, degrees."""
    speckle_looks: float = 4.0
    """Looks of the Gamma speckle (mean 1, variance 1/looks); 0 turns speckle off."""
    seed: int = 0
    """Seed of every random draw: the same options give the same survey, bit for bit."""
    encoding: str = "mono16"
    """Raw ping encoding: mono8, mono16 or 32FC1."""
    ping_spacing: float = 0.1
    """Along-track distance between pings, m (one reflectivity-map row per ping)."""
    ping_interval: float = 0.1
    """Time between pings, s."""
    map_resolution: float = 0.05
    """Across-track size of a reflectivity-map cell, m."""
    blocks: int = 60
    """Bright blocks (with heights, so with acoustic shadows) scattered over the map."""
    ground_resolution: float = 0.05
    """Canonical bin size written into the parameter file and used for the patch pairs, m."""
    nadir_angle_deg: float = 30.0
    """Nadir cut of the canonical transform used for the patch pairs, degrees."""
    keypoints_per_set: int = 20
    """Ground-truth keypoints per annotated keypoint set (one patch pair per set)."""
    set_pings: int = 60
    """Along-track extent of a keypoint set, pings."""
    set_width: float = 6.0
    """Across-track extent of a keypoint set, m."""
    pair_margin: int = 40
    """Pixels kept around a keypoint set's bounding box in a patch (ORB needs >= 32)."""
    start_time: float = 1_700_000_000.0
    """Stamp of the first ping of line 0, s since the epoch."""
    heading_deg: float = 90.0
    """Heading of every line in the world, degrees clockwise from north (90: east)."""
    origin_east: float = 0.0
    """World east of line 0's first ping, m (frame ``map``)."""
    origin_north: float = 0.0
    """World north of line 0's first ping, m."""
    roll_amplitude_deg: float = 0.0
    """Peak roll, degrees (REP 103: positive lowers starboard), in [0, 20]."""
    roll_period_s: float = 7.0
    """Period of the roll, s."""
    pitch_amplitude_deg: float = 0.0
    """Peak pitch, degrees (REP 103: positive lowers the bow), in [0, 20]."""
    pitch_period_s: float = 11.0
    """Period of the pitch, s."""

    def __post_init__(self) -> None:
        _int_at_least("lines", self.lines, 1)
        _int_at_least("pings", self.pings, 2)
        _int_at_least("samples", self.samples, 16)
        _int_at_least("blocks", self.blocks, 0)
        _int_at_least("keypoints_per_set", self.keypoints_per_set, 1)
        _int_at_least("set_pings", self.set_pings, 1)
        _int_at_least("pair_margin", self.pair_margin, 0)
        _int_at_least("seed", self.seed, 0)
        for name in ("slant_range", "ping_spacing", "ping_interval", "map_resolution",
                     "ground_resolution", "set_width", "roll_period_s", "pitch_period_s"):
            _positive(name, getattr(self, name))
        _at_least("line_spacing", self.line_spacing, 0.0)
        _at_least("altitude_amplitude", self.altitude_amplitude, 0.0)
        _at_least("speckle_looks", self.speckle_looks, 0.0)
        for name in ("heading_deg", "origin_east", "origin_north"):
            if not math.isfinite(_number(name, getattr(self, name))):
                raise SimulationError(f"{name} must be finite, got {getattr(self, name)!r}")
        for name in ("roll_amplitude_deg", "pitch_amplitude_deg"):
            if not 0.0 <= _number(name, getattr(self, name)) <= 20.0:
                raise SimulationError(f"{name} must be in [0, 20], got {getattr(self, name)!r}")
        _choice("law", self.law, FIXED_LAWS)
        object.__setattr__(self, "law", Law(self.law))  # frozen: the checked name, as the enum
        _choice("altitude_profile", self.altitude_profile, ALTITUDE_PROFILES)
        _choice("encoding", self.encoding, tuple(ENCODINGS))
        if not 0.0 < _number("beam_width_deg", self.beam_width_deg) < 180.0:
            raise SimulationError(
                f"beam_width_deg must be in (0, 180), got {self.beam_width_deg!r}"
            )
        if not 0.0 <= _number("depression_deg", self.depression_deg) <= 90.0:
            raise SimulationError(f"depression_deg must be in [0, 90], got {self.depression_deg!r}")
        if not 0.0 <= _number("nadir_angle_deg", self.nadir_angle_deg) < 90.0:
            raise SimulationError(
                f"nadir_angle_deg must be in [0, 90), got {self.nadir_angle_deg!r}"
            )
        if self.altitudes is not None:
            if len(self.altitudes) != self.lines:
                raise SimulationError(
                    f"altitudes gives {len(self.altitudes)} values for {self.lines} lines"
                )
            for a in self.altitudes:
                _positive("altitudes", a)
        low = min(self.line_altitudes) - self.altitude_amplitude
        high = max(self.line_altitudes) + self.altitude_amplitude
        if low < 0.5:
            raise SimulationError(
                f"the lowest altitude would be {low:g} m; keep altitude - altitude_amplitude "
                f">= 0.5 m"
            )
        if high > 0.5 * self.slant_range:
            raise SimulationError(
                f"the highest altitude {high:g} m leaves little seafloor in a slant range of "
                f"{self.slant_range:g} m; keep altitudes <= slant_range / 2"
            )

    @property
    def slant_resolution(self) -> float:
        """Slant range per sample, m."""
        return self.slant_range / self.samples

    @property
    def line_altitudes(self) -> tuple[float, ...]:
        """The base altitude of each line, m."""
        if self.altitudes is not None:
            return tuple(float(a) for a in self.altitudes)
        if self.lines == 1:
            return (8.0,)
        return tuple(float(a) for a in np.linspace(6.0, 14.0, self.lines))

    @property
    def line_offsets(self) -> tuple[float, ...]:
        """Across-track offset of each line, m, snapped to the map grid."""
        step = round(self.line_spacing / self.map_resolution) * self.map_resolution
        return tuple(i * step for i in range(self.lines))

    @property
    def full_scale(self) -> float:
        """The encoding's full-scale value."""
        return ENCODINGS[self.encoding]

    @property
    def sample_dtype(self) -> np.dtype:
        """The raw samples' type: uint8, uint16 or float32."""
        return np.dtype({"mono8": np.uint8, "mono16": np.uint16}.get(self.encoding, np.float32))

    def replace(self, **changes: object) -> SurveyOptions:
        """A validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]  # checked


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SimulationError(f"{name} must be a number, got {value!r}")
    if math.isnan(float(value)):
        raise SimulationError(f"{name} must be a number, got nan")
    return float(value)


def _positive(name: str, value: object) -> None:
    if not 0.0 < _number(name, value) < math.inf:
        raise SimulationError(f"{name} must be > 0, got {value!r}")


def _at_least(name: str, value: object, low: float) -> None:
    if not low <= _number(name, value) < math.inf:
        raise SimulationError(f"{name} must be >= {low:g}, got {value!r}")


def survey_to_world(options: SurveyOptions, x: np.ndarray | float,
                    y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Survey frame ``(x along the lines, y across, positive to starboard)`` -> world
    ``(east, north)``, m (see :class:`SurveyOptions`)."""
    psi = math.radians(options.heading_deg)
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    east = options.origin_east + x * math.sin(psi) + y * math.cos(psi)
    north = options.origin_north + x * math.cos(psi) - y * math.sin(psi)
    return east, north


def _int_at_least(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise SimulationError(f"{name} must be an integer >= {low}, got {value!r}")


def _choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise SimulationError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
