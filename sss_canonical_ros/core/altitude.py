"""Altitude at a ping's stamp (docs/spec.md section 3): interpolate, hold or refuse; live, replay.

Altitude samples are kept sorted by stamp (late arrivals are inserted where they belong). At a
ping's stamp ``t``:

- bracketed by two samples: linear interpolation between them;
- only older samples: the newest is held while ``t - stamp <= max_age``, else ``stale_altitude``;
- no sample at or before ``t``: ``no_altitude`` (never extrapolated backwards);
- the newest sample at or before ``t`` is invalid: ``invalid_altitude``.

**Validity.** An altitude is valid when it is finite and within :data:`ALTITUDE_RANGE`
(1 cm .. 12 km: below that the sonar would sit on the seafloor, above it no sea is that deep),
so values such as 1e-30, 1e30 or 3.4e38 (a float32 sentinel) are invalid. An invalid sample
marks a gap in the source *from its stamp on*, until the next valid sample: it never shadows a
valid sample stamped before it (a ping between a valid sample and a later invalid one holds the
valid one, within ``max_age``), never replaces a valid sample of the same stamp, and is never
an end point of an interpolation.

**Stamps from the future.** :meth:`AltitudeBuffer.add` takes the time ``now`` the sample was
received (the node's clock; a bag's log time in replay); a sample stamped more than
:data:`FUTURE_TOLERANCE` after ``now`` is refused and counted (:attr:`AltitudeBuffer.refused`):
kept, it would bracket every ping until the clock reached it, and pruning by the newest stamp
would have dropped every valid sample behind it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sss_canonical_ros.core.enums import PingStatus
from sss_canonical_ros.core.stamped import FUTURE_TOLERANCE, StampedSamples

__all__ = [
    "ALTITUDE_RANGE",
    "FUTURE_TOLERANCE",
    "INVALID_ALTITUDE",
    "NO_ALTITUDE",
    "OK",
    "STALE_ALTITUDE",
    "STAMP_GAP_HINT",
    "AltitudeBuffer",
    "AltitudeLookup",
    "stamp_gap_hint",
    "valid_altitude",
]

OK = PingStatus.OK
NO_ALTITUDE = PingStatus.NO_ALTITUDE
STALE_ALTITUDE = PingStatus.STALE_ALTITUDE
INVALID_ALTITUDE = PingStatus.INVALID_ALTITUDE

#: Valid altitudes, m, inclusive: a value outside is a gap in the source, like NaN.
ALTITUDE_RANGE: tuple[float, float] = (0.01, 12_000.0)


@dataclass(frozen=True)
class AltitudeLookup:
    """The answer for one ping: ``altitude`` (m, NaN unless ``ok``), ``reason`` (``ok``,
    ``no_altitude``, ``stale_altitude`` or ``invalid_altitude``) and ``age`` (s).

    ``age`` is the time from the newest sample used to the ping (0 when interpolated; NaN when
    there was none).
    """

    altitude: float
    reason: PingStatus
    age: float

    @property
    def ok(self) -> bool:
        """True when ``altitude`` may be used."""
        return self.reason == OK


def valid_altitude(value: float) -> bool:
    """True when ``value`` (m) is finite and within :data:`ALTITUDE_RANGE`.

    >>> valid_altitude(4.7), valid_altitude(0.0), valid_altitude(3.4e38), valid_altitude(1e-30)
    (True, False, False, False)
    """
    low, high = ALTITUDE_RANGE
    return low <= value <= high  # False for NaN too



class AltitudeBuffer(StampedSamples[float]):
    """A bounded, stamp-sorted buffer of altitude samples.

    Args:
        max_age: how long the newest sample may be held past its stamp, s (>= 0).
        horizon: samples older than the newest by more than this are dropped, s.
        capacity: at most this many samples are kept (the oldest go first).
    """

    @property
    def newest(self) -> tuple[float, float] | None:
        """``(stamp, altitude)`` of the newest sample, or None."""
        return self.newest_sample

    def _replaces(self, new: float, old: float) -> bool:
        # A repeated stamp replaces the earlier value, but a gap never replaces a value.
        return valid_altitude(new) or not valid_altitude(old)

    def add(self, stamp: float, altitude: float, now: float | None = None) -> bool:
        """Add a sample (any order); False when it is refused (stamped beyond ``now`` +
        :data:`FUTURE_TOLERANCE`, counted in :attr:`refused`). Invalid values are kept: they
        mark the source's gaps."""
        stamp, altitude = float(stamp), float(altitude)
        if not math.isfinite(stamp):
            raise ValueError(f"altitude stamp must be finite, got {stamp!r}")
        return self.insert(stamp, altitude, now)

    def at(self, stamp: float) -> AltitudeLookup:
        """The altitude at ``stamp`` (s), or why there is none."""
        near = self.bracket(stamp)
        if near is None:
            return AltitudeLookup(math.nan, NO_ALTITUDE, math.nan)
        _, t0, v0, t1, v1 = near
        if not valid_altitude(v0):  # a gap at t0: it lasts until the next valid sample
            return AltitudeLookup(math.nan, INVALID_ALTITUDE, stamp - t0)
        if t0 == stamp:
            return AltitudeLookup(v0, OK, 0.0)
        if v1 is not None and valid_altitude(v1):
            w = (stamp - t0) / (t1 - t0)
            return AltitudeLookup(v0 + w * (v1 - v0), OK, 0.0)
        # Only older samples, or a gap after the ping that must not shadow v0: hold v0.
        age = stamp - t0
        if age > self.max_age:
            return AltitudeLookup(math.nan, STALE_ALTITUDE, age)
        return AltitudeLookup(v0, OK, age)


#: A ping this far (s) from the newest altitude sample points at two clocks, not a gap.
STAMP_GAP_HINT = 30.0


def stamp_gap_hint(ping_stamp: float, altitude_stamp: float | None, max_age: float) -> str:
    """One line saying why pings find no altitude when the two streams run on different
    clocks (a bag played into a live node: pings carry the recording's stamps, headerless
    altitudes the node's clock), or ``""`` when the stamps are close."""
    if altitude_stamp is None or not math.isfinite(ping_stamp):
        return ""
    gap = float(ping_stamp) - float(altitude_stamp)
    if abs(gap) <= max(STAMP_GAP_HINT, 10.0 * max_age):
        return ""
    return (f"pings are stamped {abs(gap):.0f} s {'after' if gap > 0 else 'before'} the newest "
            f"altitude sample, so none finds its altitude: two clocks? Playing a bag: "
            f"`ros2 bag play --clock` with the node's use_sim_time:=true (launch argument), and "
            f"stamped altitude (sensor_msgs/Range, altitude_type range, as import-xtf writes it)")
