"""Bridging the sonar's altitude over the pings where its first-return pick fails
(docs/spec.md section 3, "Altitude from the sonar").

The first-return estimator (core/bottom.py) accepts a ping's pick when it is confident, holds
its running estimate for a few pings, and else gives none: the ping would be skipped as
``no_sonar_altitude``. Aeration, a school over the fish, a noisy ping lose the pick in runs of
up to a second or two while the floor goes on as before. The gap is bridged from the confident
picks around it, never further than ``sonar_bridge_time`` seconds from one:

- **offline** (:class:`AltitudeBridge`; replay, mosaic, pairs, batch, through io/survey.py):
  a fixed-lag forward-backward pass. A ping without a pick waits until the picks after its gap
  are in (at most ``sonar_bridge_time + FIT_SPAN`` of survey time, bounded in pings by
  :data:`MAX_WAITING`), then takes the robust line through the picks of both sides of its gap
  (:data:`FIT_SPAN` seconds of them each), at its own stamp;
- **live** (:class:`AltitudePredictor`; the node): the same line through the last
  :data:`FIT_SPAN` seconds of picks, extrapolated to the ping's stamp: a prediction bounded in
  time.

The line is robust (:func:`robust_level`): Theil-Sen to start, then Tukey-biweight reweighting
with the scale of the picks' own scatter (at least :data:`MIN_SCALE` of the altitude), so a
wreck or a water-column target that pulled a few picks next to the gap does not pull the
bridge. Accepted picks are never changed: only pings without one are bridged, and they are
counted (``altitude_bridged``).

>>> bridge = AltitudeBridge(max_time=2.0)
>>> out = []
>>> for i in range(40):                     # 10 Hz, the floor descending 0.1 m/s
...     t = i * 0.1
...     pick = math.nan if 10 <= i < 20 else 8.0 - 0.1 * t
...     out += bridge.push(i, t, pick, wants=not math.isfinite(pick))
>>> out += bridge.flush()
>>> [round(v, 3) for k, v in out if k in (10, 15, 19)]
[7.9, 7.85, 7.81]
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.bottom import NO_SONAR_ALTITUDE, SonarAltitude
from sss_canonical_ros.core.enums import AltitudeSource, FirstReturnStatus, PingStatus

__all__ = [
    "FIT_SPAN",
    "MAX_WAITING",
    "MIN_SCALE",
    "AltitudeBridge",
    "AltitudePredictor",
    "bridge_anchor",
    "robust_level",
    "robust_line",
    "wants_bridge",
]

#: Seconds of confident picks each side of a gap that the line goes through.
FIT_SPAN = 2.0
#: Pings that may wait for the picks after their gap (bounds the offline lag in memory).
MAX_WAITING = 2048
#: The robust scale of the picks is at least this fraction of the altitude, and 2 cm: a
#: handful of equal picks (a quantised first return) must not reject every other one.
MIN_SCALE = 0.005
_BIWEIGHT = 4.685  # Tukey's constant, in robust scales
_ITERATIONS = 5


def robust_level(times: np.ndarray, values: np.ndarray, at: float) -> float:
    """The robust straight line through ``(times, values)`` (s, m), evaluated at ``at``.

    One point gives its value; two or more a Theil-Sen line refined by Tukey-biweight
    reweighting (points beyond 4.685 robust scales from the line get no weight). NaN with no
    point.

    >>> t = np.arange(10.0)
    >>> y = 5.0 + 0.1 * t
    >>> y[[2, 3]] += 2.0                  # two picks on a target
    >>> round(robust_level(t, y, 12.0), 6)
    6.2
    """
    level, slope = robust_line(times, values, at)
    return level


def robust_line(times: np.ndarray, values: np.ndarray, at: float) -> tuple[float, float]:
    """``(level at `at`, slope)`` of :func:`robust_level`'s line (slope 0 for one point)."""
    t = np.asarray(times, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    if t.size == 0:
        return math.nan, 0.0
    if t.size == 1 or float(np.ptp(t)) == 0.0:
        return float(np.median(y)), 0.0
    dt = t - at
    i, j = np.triu_indices(t.size, k=1)
    span = dt[j] - dt[i]
    keep = span != 0
    slope = float(np.median((y[j] - y[i])[keep] / span[keep]))
    level = float(np.median(y - slope * dt))
    floor = max(MIN_SCALE * abs(level), 0.02)
    for _ in range(_ITERATIONS):
        r = y - (level + slope * dt)
        scale = max(1.4826 * float(np.median(np.abs(r))), floor)
        u = r / (_BIWEIGHT * scale)
        w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        total = float(w.sum())
        if total <= 0.0 or np.count_nonzero(w) < 2:
            break
        mean_t, mean_y = float(w @ dt) / total, float(w @ y) / total
        var_t = float(w @ (dt - mean_t) ** 2) / total
        if var_t <= 0.0:
            return mean_y, 0.0
        slope = float(w @ ((dt - mean_t) * y)) / total / var_t
        level = mean_y - slope * mean_t
    return level, slope


def bridge_anchor(sonar: SonarAltitude | None) -> float:
    """The altitude a ping's pick contributes to a bridge: its own accepted detection, m
    (NaN when the estimator did not accept this ping's return)."""
    if sonar is None or sonar.reason != FirstReturnStatus.OK:
        return math.nan
    return float(sonar.detected)


def wants_bridge(sonar: SonarAltitude | None, reason: str, source: AltitudeSource) -> bool:
    """True when a ping's altitude is the sonar's (or would be, and there is none) and the
    sonar did not accept its pick: a held estimate or none at all."""
    if sonar is None or sonar.reason == FirstReturnStatus.OK:
        return False
    return reason == NO_SONAR_ALTITUDE or (reason == PingStatus.OK
                                           and source is AltitudeSource.SONAR)


@dataclass
class _Waiting:
    key: int  # the adapter's own sequence number
    stamp: float
    wants: bool


class _Picks:
    """The confident picks ``(stamp s, altitude m)`` in stamp order, trimmed from the old end."""

    def __init__(self) -> None:
        self.times: deque[float] = deque()
        self.values: deque[float] = deque()

    def add(self, stamp: float, value: float) -> None:
        if self.times and stamp < self.times[-1]:
            # Time ran back (a bag played again, a clock reset): the track starts afresh.
            self.times.clear()
            self.values.clear()
        self.times.append(stamp)
        self.values.append(value)

    def trim(self, before: float) -> None:
        while self.times and self.times[0] < before:
            self.times.popleft()
            self.values.popleft()

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.fromiter(self.times, float), np.fromiter(self.values, float)


class AltitudeBridge:
    """Offline: pings in track order in, each out with its bridged altitude (NaN: none).

    ``push(key, stamp, anchor, wants)`` for every ping: ``anchor`` its accepted pick (m, NaN
    without one, :func:`bridge_anchor`), ``wants`` whether it should be bridged
    (:func:`wants_bridge`). It returns the ``(key, altitude)`` of the pings now decided, in the
    order they came; :meth:`flush` the rest at the end. A ping that does not want a bridge
    passes as soon as every ping before it has.

    Args:
        max_time: the longest a bridged ping may be from a confident pick, s (> 0).
    """

    def __init__(self, max_time: float) -> None:
        if not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be > 0 s, got {max_time!r}")
        self.max_time = float(max_time)
        self._lag = self.max_time + FIT_SPAN
        self._waiting: deque[_Waiting] = deque()
        self._picks = _Picks()
        self._newest = -math.inf
        self._line_of = (math.nan, math.nan)  # the gap (previous, next pick) of the line
        self._line = (math.nan, math.nan, 0.0)  # its (stamp, level there, slope)
        self.bridged = 0  # pings given an altitude

    def push(self, key: int, stamp: float, anchor: float, wants: bool
             ) -> list[tuple[int, float]]:
        """Add one ping; the pings decided by it (see the class docstring)."""
        stamp = float(stamp)
        if math.isfinite(anchor):
            self._picks.add(stamp, float(anchor))
        self._newest = max(self._newest, stamp)
        self._waiting.append(_Waiting(key, stamp, bool(wants)))
        return self._release(final=False)

    def flush(self) -> list[tuple[int, float]]:
        """Every ping still waiting, decided with the picks there are."""
        return self._release(final=True)

    def _release(self, final: bool) -> list[tuple[int, float]]:
        out: list[tuple[int, float]] = []
        while self._waiting:
            head = self._waiting[0]
            if head.wants and not final and not self._ready(head.stamp):
                break
            self._waiting.popleft()
            value = self._bridge(head.stamp) if head.wants else math.nan
            self.bridged += math.isfinite(value)
            out.append((head.key, value))
        oldest = self._waiting[0].stamp if self._waiting else self._newest
        self._picks.trim(oldest - self._lag)
        return out

    def _ready(self, stamp: float) -> bool:
        """Every pick that can serve a ping at ``stamp`` is in (or too many pings wait)."""
        if len(self._waiting) > MAX_WAITING or self._newest >= stamp + self._lag:
            return True
        times = self._picks.times
        return bool(times) and times[-1] > stamp and self._newest >= (
            self._next_pick(stamp) + FIT_SPAN)

    def _next_pick(self, stamp: float) -> float:
        for t in self._picks.times:  # a few seconds of picks: a scan is cheap
            if t > stamp:
                return t
        return math.inf

    def _bridge(self, stamp: float) -> float:
        """The robust line through the picks either side of the gap around ``stamp``."""
        times, values = self._picks.arrays()
        before, after = times <= stamp, times > stamp
        t_prev = float(times[before][-1]) if before.any() else -math.inf
        t_next = float(times[after][0]) if after.any() else math.inf
        if min(stamp - t_prev, t_next - stamp) > self.max_time:
            return math.nan  # too far from any confident pick
        if self._line_of != (t_prev, t_next):  # one line serves every ping of a gap
            use = ((times <= t_prev) & (times >= t_prev - FIT_SPAN)) | (
                (times >= t_next) & (times <= t_next + FIT_SPAN))
            self._line_of = (t_prev, t_next)
            self._line = (stamp, *robust_line(times[use], values[use], stamp))
        at, level, slope = self._line
        return level + slope * (stamp - at)


class AltitudePredictor:
    """Live: the altitude of a ping without a pick, predicted from the picks before it.

    ``add(stamp, anchor)`` for every ping in arrival order (:func:`bridge_anchor`);
    ``predict(stamp)`` is the robust line through the last :data:`FIT_SPAN` seconds of picks
    at ``stamp``, NaN when the newest pick is more than ``max_time`` older (or there is none).
    """

    def __init__(self, max_time: float) -> None:
        if not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be > 0 s, got {max_time!r}")
        self.max_time = float(max_time)
        self._picks = _Picks()

    def add(self, stamp: float, anchor: float) -> None:
        """One ping's accepted pick (NaN: none)."""
        if math.isfinite(anchor):
            self._picks.add(float(stamp), float(anchor))
            self._picks.trim(float(stamp) - FIT_SPAN)

    def predict(self, stamp: float) -> float:
        """The predicted altitude at ``stamp`` (s), m, or NaN (see the class docstring)."""
        times = self._picks.times
        if not times or not (0.0 <= stamp - times[-1] <= self.max_time):
            return math.nan
        t, y = self._picks.arrays()
        return robust_level(t, y, float(stamp))
