"""Altitude from the sonar itself: the first seafloor return of each ping, streamed.

A sidescan ping starts with the transmit pulse (saturated samples), then the water column
(low noise, the odd fish), then the seafloor. On a flat floor the first seafloor return comes
from the steepest ray the beam insonifies, and real sonars come in two kinds
(:class:`~sss_canonical_ros.core.enums.FirstReturnKind`, docs/real-sonars.md):

- **beam edge**: a beam tilted down that sees nothing at nadir. Its lower -3 dB edge is at
  depression ``depression_deg + beam_width_deg / 2``, so the echo ramps up from slant range
  ``h / sin(edge)`` and ``h = r_first * sin(min(edge, 90 deg))`` (the repository's Marine
  Sonic file, default 30 + 60 / 2 degrees: the ramp starts at 1.15 h);
- **nadir**: a beam wide enough to see nadir, where the floor returns a sharp specular spike
  at exactly ``h``: ``h = r_first`` (a Reson SeaBat: a spike 6 times the far-range level).

The kind is told from the data, not from the configuration: a first return whose peak, within
:data:`SPIKE_RANGE` of its onset, is at least :data:`SPIKE_RATIO` times the floor's level
further out is a nadir spike; the kind of the last :data:`KIND_WINDOW` accepted pings' returns
(a majority) decides the factor. Where a recorded altitude exists, :meth:`SonarAltitudeEstimator
.calibrate` learns the factor itself (the median ratio of recorded altitude to first return over
the last :data:`CALIBRATION_WINDOW` pings, used from :data:`CALIBRATION_MIN` on). A pitched
vehicle tilts the fan, which lengthens a beam-edge return: ``h`` is multiplied by
``cos(pitch)`` there; the nadir echo is the floor's nearest point whatever the attitude.

Per side (:func:`side_returns`), robust to speckle, water-column noise and targets (samples
are linear echo levels, >= 0, as the transform takes them; not dB):

1. skip the transmit pulse: the leading run of samples at least half the first sample, plus
   two samples;
2. work on log intensity smoothed over :data:`SMOOTHING_RANGE` of slant range;
3. the water level is the median over the first :data:`WATER_RANGE` after the pulse, the
   seafloor level the 75th percentile of the rest; a side whose contrast is below
   :data:`MIN_CONTRAST` (6 dB) has no return. So the seafloor must fill at least a quarter
   of the range: altitudes up to about half the slant range (the usual sidescan set-up is
   10 to 20 %), and at least :data:`WATER_RANGE` plus the pulse;
4. a *return* starts at a sample above half-way (in log) between the two levels that stays
   above it for most (80 %) of the next :data:`PERSISTENCE_RANGE` (a fish, shorter than that,
   is passed over), after water; up to :data:`MAX_RETURNS` per side;
5. a return is *floor-like* when it stays above the threshold over :data:`FLOOR_FRACTION` of
   the range from its onset to twice its range: the seafloor goes on, a target in the water
   column (followed by water before the floor) does not.

Across sides and pings (:class:`SonarAltitudeEstimator`), a track:

- with a running estimate (the median of the last ``smoothing`` accepted pings), each side's
  return nearest to it is taken; the sides agree within 10 % (their mean) or the one nearer
  the estimate wins. A jump larger than ``max(max_jump, max_jump_fraction * h)`` is an
  ``outlier``; the track re-locks onto a new level only when ``max_rejections`` pings in a
  row jump to it *with both sides agreeing* (a real step of the floor is seen on both sides,
  a target in the water column on one);
- without one (the start, or after ``relock_after`` pings without an accepted return), each
  side's first floor-like return; sides that disagree are refused (``sides_disagree``);
- a ping without a usable return holds the estimate for at most ``max_hold`` pings.

:func:`select_altitude` combines it with the altitude topic for the parameter
``altitude_source`` (``topic``, ``sonar`` or ``topic_then_sonar``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.altitude import AltitudeLookup
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.enums import (
    AltitudeSource,
    FirstReturnKind,
    FirstReturnStatus,
    PingStatus,
)
from sss_canonical_ros.core.transform import display_to_sides

__all__ = [
    "ALTITUDE_SOURCES",
    "CALIBRATION_MIN",
    "CALIBRATION_WINDOW",
    "KIND_WINDOW",
    "MIN_CONTRAST",
    "NO_RETURN",
    "NO_SONAR_ALTITUDE",
    "OUTLIER",
    "PERSISTENCE_RANGE",
    "SIDES_DISAGREE",
    "SMOOTHING_RANGE",
    "SPIKE_RANGE",
    "SPIKE_RATIO",
    "ULTRASOUND",
    "WATER_RANGE",
    "AltitudeChoice",
    "SideReturn",
    "SonarAltitude",
    "SonarAltitudeEstimator",
    "beam_edge_factor",
    "first_return_ranges",
    "range_fields",
    "select_altitude",
    "side_returns",
]

#: ``sensor_msgs/Range.radiation_type`` of a sonar.
ULTRASOUND = 0

#: Values of the node/replay parameter ``altitude_source``.
ALTITUDE_SOURCES: tuple[str, ...] = AltitudeSource.values()

OK = FirstReturnStatus.OK
NO_RETURN = FirstReturnStatus.NO_RETURN
SIDES_DISAGREE = FirstReturnStatus.SIDES_DISAGREE
OUTLIER = FirstReturnStatus.OUTLIER
#: Reason of :func:`select_altitude` when the sonar was asked and had no estimate.
NO_SONAR_ALTITUDE = PingStatus.NO_SONAR_ALTITUDE

#: Slant range the log intensity is smoothed over, m.
SMOOTHING_RANGE = 0.2
#: Slant range after the transmit pulse taken as water column for the noise level, m.
WATER_RANGE = 0.3
#: Slant range the first return must persist over (a fish is shorter), m.
PERSISTENCE_RANGE = 0.3
#: Minimum seafloor / water-column contrast for a return, natural log (6 dB of intensity).
MIN_CONTRAST = math.log(4.0)
#: Fraction of :data:`PERSISTENCE_RANGE` the return must stay above the threshold.
PERSISTENCE_FRACTION = 0.8
#: Port and starboard agree when their first returns differ by at most this fraction.
SIDE_AGREEMENT = 0.1
#: Returns kept per side (the first ones).
MAX_RETURNS = 4
#: A floor-like return stays above the threshold over this fraction of [r, 2 r].
FLOOR_FRACTION = 0.75
#: A nadir spike peaks within this fraction of its range after its onset ...
SPIKE_RANGE = 0.05
#: ... at least this many times the floor's median level over [1.3 r, 2 r].
SPIKE_RATIO = 3.0
#: Accepted pings whose returns vote on the first-return kind.
KIND_WINDOW = 25
#: Pings of (recorded altitude, first return) the calibration keeps, and needs.
CALIBRATION_WINDOW = 200
CALIBRATION_MIN = 20


def _samples(metres: float, slant_resolution: float, odd: bool = False) -> int:
    k = max(3, int(round(metres / slant_resolution)))
    return k | 1 if odd else k


@dataclass(frozen=True)
class SideReturn:
    """One return on one side: its slant range (m, the onset sample's centre), whether it
    looks like the floor going on (:data:`FLOOR_FRACTION`) and whether it is a nadir spike."""

    slant_range: float
    floor_like: bool
    spike: bool


def _side_returns(x: np.ndarray, dr: float, r0: float) -> list[SideReturn]:
    """One side near to far ``(n,)`` -> its returns in range order (empty: none)."""
    n = x.shape[0]
    below = x < 0.5 * x[0] if x[0] > 0 else np.ones(n, dtype=bool)
    start = int(np.argmax(below)) + 2 if below.any() else n
    water = _samples(WATER_RANGE, dr)
    run = _samples(PERSISTENCE_RANGE, dr)
    if n - start < water + run:
        return []
    tail = x[start:].astype(np.float64)
    finite = np.isfinite(tail)
    if not finite.all():
        tail = np.where(finite, tail, 0.0)
    level = float(np.percentile(tail, 75))
    if not level > 0:
        return []
    logs = np.log(np.maximum(tail, 1e-3 * level))
    sea = math.log(level)
    still = float(np.median(logs[:water]))
    if sea - still < MIN_CONTRAST:
        return []
    width = _samples(SMOOTHING_RANGE, dr, odd=True)
    smooth = np.convolve(logs, np.full(width, 1.0 / width), mode="same")
    above = smooth > still + 0.5 * (sea - still)
    count = np.concatenate(([0], np.cumsum(above)))
    ahead = (count[run:] - count[:-run]) >= PERSISTENCE_FRACTION * run  # (len - run + 1,)
    hit = above[: ahead.shape[0]] & ahead
    # Onsets: a hit after at least a persistence range without one (water before it).
    idx = np.flatnonzero(hit)
    if idx.size == 0:
        return []
    onsets = idx[np.concatenate(([True], np.diff(idx) > run))][:MAX_RETURNS]
    lin = np.convolve(tail, np.full(3, 1.0 / 3.0), mode="same")
    m = tail.shape[0]
    out = []
    for i in onsets:
        i = int(i)
        r = r0 + (start + i + 0.5) * dr
        span = max(run, int(round(r / dr)))  # samples from r to 2 r
        floor_like = (count[min(m, i + span)] - count[i]) >= FLOOR_FRACTION * min(span, m - i)
        near = lin[i:i + max(3, int(round(SPIKE_RANGE * r / dr)))]
        lo, hi = i + int(round(0.3 * r / dr)), min(m, i + span)
        far = float(np.median(tail[lo:hi])) if hi - lo >= run else level
        spike = bool(near.size and far > 0 and near.max() >= SPIKE_RATIO * far)
        out.append(SideReturn(r, bool(floor_like), spike))
    return out


def side_returns(sides: np.ndarray, config: CanonicalConfig) -> tuple[list[SideReturn], ...]:
    """``(2, n)`` sides near to far (port, starboard) -> each side's returns, range order."""
    sides = np.asarray(sides, dtype=np.float64)
    if sides.ndim != 2 or sides.shape[0] != 2:
        raise ValueError(f"sides must be (2, n) port and starboard, got shape {sides.shape}")
    dr, r0 = config.slant_resolution, config.first_sample_range
    return tuple(_side_returns(side, dr, r0) for side in sides)


def _first_floor(returns: list[SideReturn]) -> SideReturn | None:
    for r in returns:
        if r.floor_like:
            return r
    return returns[0] if returns else None


def first_return_ranges(sides: np.ndarray, config: CanonicalConfig) -> np.ndarray:
    """``(2, n)`` sides near to far (port, starboard) -> ``(2,)`` first-return slant range, m:
    each side's first floor-like return (else its first return); NaN for a side with none."""
    return np.array([r.slant_range if (r := _first_floor(side)) is not None else math.nan
                     for side in side_returns(sides, config)])


def beam_edge_factor(config: CanonicalConfig) -> float:
    """``sin`` of the beam's lower edge depression (altitude / first return, level)."""
    return math.sin(math.radians(min(config.depression_deg + config.beam_width_deg / 2.0,
                                     90.0)))


@dataclass(frozen=True)
class SonarAltitude:
    """The sonar's altitude at one ping.

    ``altitude`` (m) is the running estimate: finite when this ping's return was accepted
    (``reason`` ``ok``) or while an earlier estimate is held (``held`` true, ``reason`` says
    why this ping did not count: ``no_return``, ``sides_disagree`` or ``outlier``); NaN once
    nothing can be held. ``first_return`` is the slant range of each side's return used (m,
    port then starboard, NaN where none), ``detected`` this ping's own altitude (m) and
    ``kind`` the first-return model that turned ranges into altitudes.
    """

    altitude: float
    reason: FirstReturnStatus
    held: bool
    first_return: tuple[float, float]
    detected: float
    kind: FirstReturnKind = FirstReturnKind.BEAM_EDGE

    @property
    def usable(self) -> bool:
        """True when ``altitude`` may be used."""
        return math.isfinite(self.altitude)


class SonarAltitudeEstimator:
    """Streaming altitude from the first seafloor return: call it once per ping, in order.

    Args:
        config: the transform's configuration (slant layout and beam geometry).
        smoothing: pings in the running median (>= 1).
        max_jump: smallest jump from the running median that counts as an outlier, m.
        max_jump_fraction: ... or this fraction of the running median, if larger.
        max_rejections: consecutive two-sided outliers at one level after which it re-locks.
        max_hold: pings an estimate is held when a ping gives none.
        relock_after: pings without an accepted return after which the track starts afresh.

    >>> from sss_canonical_ros.core import CanonicalConfig
    >>> est = SonarAltitudeEstimator(CanonicalConfig(slant_resolution=0.05,
    ...                                              ground_resolution=0.05))
    >>> r = (np.arange(400) + 0.5) * 0.05       # each sample's slant range, m
    >>> side = np.where(r < 5.0, 2.0, 200.0)    # dark water column, the floor from 5 m
    >>> side[:3] = 4000.0                       # the transmit pulse
    >>> a = est(np.concatenate([side[::-1], side]), pitch_deg=0.0)   # a display row
    >>> a.reason.value, a.first_return, a.kind.value
    ('ok', (5.025, 5.025), 'beam_edge')
    >>> round(a.altitude, 2)   # the first return is the beam's lower edge, not nadir
    4.35
    >>> est.calibrate(5.0)     # optional: where a recorded altitude exists
    """

    def __init__(
        self,
        config: CanonicalConfig,
        smoothing: int = 5,
        max_jump: float = 0.5,
        max_jump_fraction: float = 0.15,
        max_rejections: int = 5,
        max_hold: int = 5,
        relock_after: int = 25,
    ) -> None:
        if not isinstance(config, CanonicalConfig):
            raise TypeError(f"config must be a CanonicalConfig, got {type(config).__name__}")
        if smoothing < 1 or max_rejections < 1 or max_hold < 0 or relock_after < 1:
            raise ValueError(
                f"smoothing, max_rejections and relock_after must be >= 1 and max_hold >= 0, "
                f"got {smoothing!r}, {max_rejections!r}, {relock_after!r}, {max_hold!r}"
            )
        if not (max_jump > 0 and max_jump_fraction >= 0):
            raise ValueError(f"max_jump must be > 0 m, got {max_jump!r}")
        self._config = config
        self._edge = beam_edge_factor(config)
        self._history: deque[float] = deque(maxlen=smoothing)
        self._max_jump = float(max_jump)
        self._max_jump_fraction = float(max_jump_fraction)
        self._max_rejections = int(max_rejections)
        self._max_hold = int(max_hold)
        self._relock_after = int(relock_after)
        self._rejected = 0
        self._pending = math.nan  # the level a run of two-sided outliers jumps to
        self._missed = 0
        self._kinds: deque[bool] = deque(maxlen=KIND_WINDOW)  # spike or not, accepted pings
        self._ratios: deque[float] = deque(maxlen=CALIBRATION_WINDOW)
        self._last_level_range = math.nan  # this ping's used first return x cos(pitch)

    @property
    def kind(self) -> FirstReturnKind:
        """The first-return model in use (see the module docstring)."""
        if len(self._ratios) >= CALIBRATION_MIN:
            return FirstReturnKind.CALIBRATED
        if self._kinds and 2 * sum(self._kinds) > len(self._kinds):
            return FirstReturnKind.NADIR
        return FirstReturnKind.BEAM_EDGE

    @property
    def range_factor(self) -> float:
        """Altitude / first-return range of a level vehicle, under :attr:`kind`."""
        kind = self.kind
        if kind is FirstReturnKind.CALIBRATED:
            return float(np.median(self._ratios))
        return 1.0 if kind is FirstReturnKind.NADIR else self._edge

    @property
    def estimate(self) -> float:
        """The running median, m, or NaN before the first accepted ping."""
        return float(np.median(self._history)) if self._history else math.nan

    def reset(self) -> None:
        """Forget every ping (and the calibration)."""
        self._history.clear()
        self._kinds.clear()
        self._ratios.clear()
        self._rejected = 0
        self._pending = math.nan
        self._missed = 0

    def calibrate(self, recorded_altitude: float) -> None:
        """Learn the factor from a recorded altitude at the ping last estimated (m; ignored
        when not finite and positive, or when that ping had no return)."""
        a = float(recorded_altitude)
        if math.isfinite(a) and a > 0 and math.isfinite(self._last_level_range) and (
                self._last_level_range > 0):
            self._ratios.append(a / self._last_level_range)

    def __call__(self, row: np.ndarray, pitch_deg: float = 0.0) -> SonarAltitude:
        """The altitude at one ping: ``row`` ``(2n,)`` display order, ``pitch_deg`` if known."""
        row = np.asarray(row)
        if row.ndim != 1 or row.shape[0] % 2 or row.shape[0] == 0 or row.dtype.kind not in "uif":
            raise ValueError(
                f"a ping is one display row (2n,) of numbers, got shape {row.shape} of {row.dtype}"
            )
        returns = side_returns(display_to_sides(row[np.newaxis])[0], self._config)
        pitch = math.radians(float(pitch_deg)) if math.isfinite(pitch_deg) else 0.0
        cos_pitch = math.cos(pitch)
        if self._missed >= self._relock_after:
            self._history.clear()  # lost for long: start afresh
        running = self.estimate
        chosen = [self._choose(side, running, cos_pitch) for side in returns]
        ranges = np.array([c.slant_range if c is not None else math.nan for c in chosen])
        spikes = [c.spike for c in chosen if c is not None]
        scale = self._scale(spikes, cos_pitch)
        reason, detected = self._fuse(ranges, running, scale)
        self._last_level_range = (detected / scale * cos_pitch) if reason == OK else math.nan
        if reason == OK and math.isfinite(running) and self._jumps(detected, running):
            both = bool(np.isfinite(ranges).all()) and abs(ranges[0] - ranges[1]) <= (
                SIDE_AGREEMENT * float(np.min(ranges)))
            same = math.isfinite(self._pending) and not self._jumps(detected, self._pending)
            if both:
                self._rejected = self._rejected + 1 if same else 1
                self._pending = detected
            if both and self._rejected >= self._max_rejections:
                self._history.clear()  # a real step of the floor: re-lock onto it
            else:
                reason = OUTLIER
        first = (float(ranges[0]), float(ranges[1]))
        kind = self.kind
        if reason == OK:
            self._rejected = 0
            self._pending = math.nan
            self._history.append(detected)
            self._kinds.extend(spikes)
            self._missed = 0
            return SonarAltitude(self.estimate, OK, False, first, detected, kind)
        self._missed += 1
        hold = self._missed <= self._max_hold and math.isfinite(running)
        return SonarAltitude(running if hold else math.nan, reason, hold, first, detected, kind)

    def _jumps(self, value: float, level: float) -> bool:
        return abs(value - level) > max(self._max_jump, self._max_jump_fraction * level)

    def _scale(self, spikes: list[bool], cos_pitch: float) -> float:
        """Altitude / slant range of this ping's returns. The nadir echo is the floor's
        nearest point whatever the attitude; pitch only lengthens the beam-edge return."""
        kind = self.kind
        if not self._kinds and kind is not FirstReturnKind.CALIBRATED and spikes:
            kind = (FirstReturnKind.NADIR if 2 * sum(spikes) > len(spikes)
                    else FirstReturnKind.BEAM_EDGE)  # no vote yet: this ping's own
        if kind is FirstReturnKind.NADIR:
            return 1.0
        if kind is FirstReturnKind.CALIBRATED:
            return float(np.median(self._ratios)) * cos_pitch
        return self._edge * cos_pitch

    def _choose(self, returns: list[SideReturn], running: float,
                cos_pitch: float) -> SideReturn | None:
        """The side's return the track takes: nearest the running estimate, else the first
        floor-like one."""
        if not returns:
            return None
        if math.isfinite(running):
            factor = self._scale([], cos_pitch)
            best = min(returns, key=lambda r: abs(r.slant_range * factor - running))
            if not self._jumps(best.slant_range * factor, running):
                return best
        return _first_floor(returns)

    def _fuse(self, ranges: np.ndarray, running: float,
              scale: float) -> tuple[FirstReturnStatus, float]:
        port, starboard = ranges
        found = np.isfinite(ranges)
        if not found.any():
            return NO_RETURN, math.nan
        if found.all():
            if abs(port - starboard) <= SIDE_AGREEMENT * min(port, starboard):
                return OK, 0.5 * (port + starboard) * scale
            if not math.isfinite(running):
                return SIDES_DISAGREE, math.nan
            heights = ranges * scale
            return OK, float(heights[np.argmin(np.abs(heights - running))])
        return OK, float(ranges[found][0]) * scale


@dataclass(frozen=True)
class AltitudeChoice:
    """The altitude used for a ping: ``altitude`` m (NaN unless ``ok``), ``reason``, ``source``.

    ``source`` is ``topic`` or ``sonar`` (where the value came from, or was last looked for).
    """

    altitude: float
    reason: PingStatus
    source: AltitudeSource

    @property
    def ok(self) -> bool:
        """True when ``altitude`` may be used."""
        return self.reason == PingStatus.OK


def select_altitude(
    source: AltitudeSource | str, topic: AltitudeLookup | None, sonar: SonarAltitude | None
) -> AltitudeChoice:
    """The altitude for a ping under ``altitude_source`` = ``source``.

    ``topic``: the AltitudeBuffer's answer, as is. ``sonar``: the estimator's (reason
    :data:`NO_SONAR_ALTITUDE` when it has none). ``topic_then_sonar``: the topic's when it is
    ``ok``, else the sonar's when usable, else the topic's reason (``no_altitude``,
    ``stale_altitude`` or ``invalid_altitude``).
    """
    if source not in ALTITUDE_SOURCES:
        raise ValueError(f"altitude_source must be one of {', '.join(ALTITUDE_SOURCES)}, "
                         f"got {source!r}")
    source = AltitudeSource(source)
    topic_, sonar_ = AltitudeSource.TOPIC, AltitudeSource.SONAR
    if source is not sonar_ and topic is None:
        raise ValueError(f"altitude_source {source} needs the topic's lookup")
    if source is not topic_ and sonar is None:
        raise ValueError(f"altitude_source {source} needs the sonar's estimate")
    if topic is not None and (source is topic_ or (
            source is AltitudeSource.TOPIC_THEN_SONAR and topic.ok)):
        return AltitudeChoice(topic.altitude, topic.reason, topic_)
    if sonar is not None and sonar.usable:
        return AltitudeChoice(sonar.altitude, PingStatus.OK, sonar_)
    if source is sonar_ or topic is None:
        return AltitudeChoice(math.nan, NO_SONAR_ALTITUDE, sonar_)
    return AltitudeChoice(math.nan, topic.reason, topic_)


def range_fields(estimate: SonarAltitude, config: CanonicalConfig,
                 n_samples: int) -> dict[str, int | float]:
    """Field values of the ``sensor_msgs/Range`` published on ``sss/altitude_estimate``.

    Plain values (the node adds the ping's header): ``radiation_type`` ULTRASOUND,
    ``field_of_view`` the vertical beam width (rad), ``min_range`` / ``max_range`` the
    altitudes the estimator can measure (above the pulse and water-level window; up to half
    the slant range), ``range`` the estimate in m, NaN when there is none (REP 117: invalid).
    """
    factor = beam_edge_factor(config)
    max_slant = config.first_sample_range + n_samples * config.slant_resolution
    return {
        "radiation_type": ULTRASOUND,
        "field_of_view": math.radians(config.beam_width_deg),
        "min_range": factor * (config.first_sample_range + WATER_RANGE + PERSISTENCE_RANGE),
        "max_range": 0.5 * max_slant,
        "range": float(estimate.altitude),
    }
