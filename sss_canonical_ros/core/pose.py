"""The vehicle's pose at a ping's stamp, and where a canonical column lies in the world
(docs/spec.md section 6). Numpy only, no ROS import.

Conventions (REP 103):

- world axes ENU: ``x`` east, ``y`` north (or a local frame's x, y), ``z`` up; the body FLU:
  ``x`` forward, ``y`` left (port), ``z`` up;
- ``heading_deg``: clockwise from north (the compass), ``90 - yaw`` where ``yaw`` is the ENU
  angle from east, counter-clockwise; kept in ``[0, 360)``;
- ``roll_deg``: about the forward axis, positive lowers starboard (raises port);
- ``pitch_deg``: about the left axis, positive lowers the bow (nose down).

Pose samples are kept sorted by stamp, as in ``core.altitude.AltitudeBuffer``.
At a ping's stamp ``t``:

- bracketed by two samples: position linearly interpolated, the angles along the shorter arc
  of the circle (so 359 deg and 1 deg meet at 0, not at 180);
- only older samples: the newest is held while ``t - stamp <= max_age``, else ``stale_pose``;
- no sample at or before ``t``: ``no_pose``.

A ping without a pose is still transformed; its pose is NaN and counted. A sample stamped
more than ``core.stamped.FUTURE_TOLERANCE`` after it was received (``now``) is refused and
counted, for the altitude's reason: it would bracket every ping until the clock reached it.
A sample may lack an orientation (a position fix only): its angles are NaN, and an
interpolation with such a sample gives NaN angles (the position is still interpolated).

World position of a canonical column (docs/spec.md section 6): with the ping at ``(x, y)``,
heading ``psi`` and the column's signed across-track offset ``o`` (port negative,
``GroundGrid.display_offsets``), the column lies at
``(x + o cos(psi), y - o sin(psi))``: ``(cos psi, -sin psi)`` is the starboard direction.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sss_canonical_ros.core.enums import PoseStatus
from sss_canonical_ros.core.stamped import StampedSamples

__all__ = [
    "NAN_POSE",
    "NO_POSE",
    "OK",
    "STALE_POSE",
    "Pose",
    "PoseBuffer",
    "PoseFrame",
    "PoseLookup",
    "angles_to_quaternion",
    "column_world_positions",
    "heading_to_yaw",
    "pitch_for_altitude",
    "quaternion_to_angles",
    "starboard_direction",
    "yaw_to_heading",
]

OK = PoseStatus.OK
NO_POSE = PoseStatus.NO_POSE
STALE_POSE = PoseStatus.STALE_POSE


class Pose(NamedTuple):
    """Position (m, in the pose's frame or projection) and attitude (deg) of the vehicle.

    A named tuple rather than a frozen dataclass: one is built for every ping, and a tuple is
    made in a third of the time.
    """

    x: float
    y: float
    heading_deg: float
    roll_deg: float = math.nan
    pitch_deg: float = math.nan

    @property
    def has_attitude(self) -> bool:
        """True when roll is known (the beam pattern can use it)."""
        return math.isfinite(self.roll_deg)


NAN_POSE = Pose(math.nan, math.nan, math.nan, math.nan, math.nan)


class PoseLookup(NamedTuple):
    """The answer for one ping: ``pose`` (NaN fields unless ``ok``), ``reason``, ``age`` (s)."""

    pose: Pose
    reason: PoseStatus
    age: float

    @property
    def ok(self) -> bool:
        """True when ``pose`` holds a position."""
        return self.reason == OK


class PoseFrame:
    """The frame (or CRS) of a run's poses, and which pose samples it admits (docs/spec.md
    section 6.1): the first sample with a frame fixes it; a sample in any other frame is
    ignored, since positions in two frames would make no map.

    >>> frame = PoseFrame()
    >>> frame.admit("map"), frame.admit("odom"), frame.admit("map"), frame.frame
    (True, False, True, 'map')
    """

    def __init__(self) -> None:
        self.frame = ""
        """The run's frame id or CRS ("" until a sample has fixed it)."""

    def admit(self, frame: str) -> bool:
        """True when a sample in ``frame`` may be used (the first one fixes the frame)."""
        if not self.frame:
            self.frame = frame
            return True
        return frame == self.frame

    def clear(self) -> None:
        """Forget the frame (a new pose source: its first sample fixes it again)."""
        self.frame = ""


def pitch_for_altitude(pose: PoseLookup | None, recorded_deg: float = 0.0) -> float:
    """The pitch (deg) that tilts the fan for the sonar's own altitude (docs/spec.md section
    6.1): the pose's where it has a finite one, else the pitch the input records with the ping
    (an XTF ping's own record), else level (0).

    >>> pitch_for_altitude(PoseLookup(Pose(0.0, 0.0, 90.0, 1.0, 3.0), OK, 0.0), 2.0)
    3.0
    >>> pitch_for_altitude(PoseLookup(Pose(0.0, 0.0, 90.0), OK, 0.0), 2.0)  # no attitude
    2.0
    >>> pitch_for_altitude(None)
    0.0
    """
    if pose is not None and pose.ok and math.isfinite(pose.pose.pitch_deg):
        return pose.pose.pitch_deg
    return recorded_deg if math.isfinite(recorded_deg) else 0.0


def _wrap180(a: float) -> float:
    """``a`` (deg) into ``[-180, 180)``."""
    return (a + 180.0) % 360.0 - 180.0


def _compass(a: float) -> float:
    """``a`` (deg) into ``[0, 360)`` (NaN stays NaN)."""
    a = a % 360.0
    return 0.0 if a >= 360.0 else a


def _lerp_angle(a0: float, a1: float, w: float) -> float:
    """Along the shorter arc from ``a0`` to ``a1`` (deg), fraction ``w``; result in [-180, 180)."""
    return _wrap180(a0 + w * _wrap180(a1 - a0))


class PoseBuffer(StampedSamples[Pose]):
    """A bounded, stamp-sorted buffer of pose samples (``AltitudeBuffer``'s rules).

    Args:
        max_age: how long the newest sample may be held past its stamp, s (>= 0).
        horizon: samples older than the newest by more than this are dropped, s.
        capacity: at most this many samples are kept (the oldest go first).

    >>> b = PoseBuffer(max_age=0.5)
    >>> b.add(10.0, 0.0, 0.0, 359.0), b.add(11.0, 2.0, 0.0, 1.0)
    (True, True)
    >>> b.at(10.5).pose.heading_deg, b.at(10.5).pose.x  # across north, halfway
    (0.0, 1.0)
    """

    def add(self, stamp: float, x: float, y: float, heading_deg: float,
            roll_deg: float = math.nan, pitch_deg: float = math.nan,
            now: float | None = None) -> bool:
        """Add a sample (any order); a repeated stamp replaces the earlier sample. False when it
        is refused: stamped beyond ``now`` (its arrival, s) + FUTURE_TOLERANCE, counted in
        :attr:`refused`.

        ValueError for a non-finite stamp or position (such a sample is no fix at all).
        """
        stamp = float(stamp)
        if not (math.isfinite(stamp) and math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"pose stamp and position must be finite, got {stamp!r}, "
                             f"({x!r}, {y!r})")
        heading = _compass(float(heading_deg))
        pose = Pose(float(x), float(y), heading, float(roll_deg), float(pitch_deg))
        return self.insert(stamp, pose, now)

    def at(self, stamp: float) -> PoseLookup:
        """The pose at ``stamp`` (s), or why there is none."""
        near = self.bracket(stamp)
        if near is None:
            return PoseLookup(NAN_POSE, NO_POSE, math.nan)
        _, t0, p0, t1, p1 = near
        if t0 == stamp:
            return PoseLookup(p0, OK, 0.0)
        if p1 is not None:
            w = (stamp - t0) / (t1 - t0)
            heading = _compass(_lerp_angle(p0.heading_deg, p1.heading_deg, w))
            pose = Pose(
                p0.x + w * (p1.x - p0.x),
                p0.y + w * (p1.y - p0.y),
                heading,
                _lerp_angle(p0.roll_deg, p1.roll_deg, w),
                _lerp_angle(p0.pitch_deg, p1.pitch_deg, w),
            )
            return PoseLookup(pose, OK, 0.0)
        age = stamp - t0
        if age > self.max_age:
            return PoseLookup(NAN_POSE, STALE_POSE, age)
        return PoseLookup(p0, OK, age)


# -- angles and quaternions ------------------------------------------------------------------


def yaw_to_heading(yaw_deg: np.ndarray | float) -> np.ndarray | float:
    """ENU yaw (from east, counter-clockwise) -> heading (from north, clockwise), [0, 360)."""
    heading = np.mod(90.0 - np.asarray(yaw_deg, dtype=np.float64), 360.0)
    # A hair below 0 comes back as 360.0 from the modulo: that is north, 0.
    return np.where(heading >= 360.0, 0.0, heading)[()]


def heading_to_yaw(heading_deg: np.ndarray | float) -> np.ndarray | float:
    """Heading (from north, clockwise) -> ENU yaw (from east, counter-clockwise), [-180, 180)."""
    return (np.mod(90.0 - np.asarray(heading_deg, dtype=np.float64) + 180.0, 360.0) - 180.0)[()]


def quaternion_to_angles(
    x: np.ndarray | float, y: np.ndarray | float, z: np.ndarray | float, w: np.ndarray | float
) -> tuple[np.ndarray | float, np.ndarray | float, np.ndarray | float]:
    """Body-to-world quaternion (REP 103: ENU world, FLU body) -> ``(heading, roll, pitch)`` deg.

    The rotation is ``Rz(yaw) Ry(pitch) Rx(roll)``; the quaternion need not be normalised (a
    zero one gives NaN). Heading in ``[0, 360)``, roll in ``(-180, 180]``, pitch in
    ``[-90, 90]``.

    >>> [float(a) for a in quaternion_to_angles(0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5))]
    [0.0, 0.0, 0.0]
    """
    q = np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, z, w))))
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.sqrt((q * q).sum(axis=0))
    qx, qy, qz, qw = q
    roll = np.degrees(np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)))
    pitch = np.degrees(np.arcsin(np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)))
    yaw = np.degrees(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))
    heading = yaw_to_heading(yaw)
    return heading, (roll + 0.0)[()], (pitch + 0.0)[()]


def angles_to_quaternion(
    heading_deg: np.ndarray | float,
    roll_deg: np.ndarray | float = 0.0,
    pitch_deg: np.ndarray | float = 0.0,
) -> tuple[np.ndarray | float, ...]:
    """``(heading, roll, pitch)`` deg -> unit quaternion ``(x, y, z, w)`` (REP 103).

    NaN roll or pitch is taken as level (0): a pose without attitude still has a heading.

    >>> [round(float(v), 6) for v in angles_to_quaternion(90.0)]  # heading east: yaw 0
    [0.0, 0.0, 0.0, 1.0]
    """
    yaw = np.radians(np.asarray(heading_to_yaw(heading_deg), dtype=np.float64))
    roll = np.radians(np.nan_to_num(np.asarray(roll_deg, dtype=np.float64), nan=0.0))
    pitch = np.radians(np.nan_to_num(np.asarray(pitch_deg, dtype=np.float64), nan=0.0))
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    qw = cr * cp * cy + sr * sp * sy
    qx = sr * cp * cy - cr * sp * sy
    qy = cr * sp * cy + sr * cp * sy
    qz = cr * cp * sy - sr * sp * cy
    return qx[()], qy[()], qz[()], qw[()]


# -- world positions -------------------------------------------------------------------------


def starboard_direction(heading_deg: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector to starboard ``(east, north) = (cos psi, -sin psi)`` for heading ``psi``."""
    psi = np.radians(np.asarray(heading_deg, dtype=np.float64))
    return np.cos(psi), -np.sin(psi)


def column_world_positions(
    x: np.ndarray | float,
    y: np.ndarray | float,
    heading_deg: np.ndarray | float,
    offsets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World ``(x, y)`` of canonical columns: ``(x + o cos psi, y - o sin psi)``.

    ``x``, ``y``, ``heading_deg`` are a ping's pose (scalars) or ``(N,)`` per ping; ``offsets``
    is ``(W,)`` signed across-track offsets of the columns, m, port negative (fractional columns
    welcome: ``GroundGrid.display_offsets`` or any offsets of your own). Returns two ``(W,)`` or
    ``(N, W)`` arrays; NaN where the pose is NaN.

    >>> e, n = column_world_positions(100.0, 200.0, 0.0, np.array([-2.0, 3.0]))  # heading north
    >>> e.tolist(), n.tolist()
    ([98.0, 103.0], [200.0, 200.0])
    """
    x = np.asarray(x, dtype=np.float64)[..., np.newaxis]
    y = np.asarray(y, dtype=np.float64)[..., np.newaxis]
    east, north = starboard_direction(np.asarray(heading_deg, dtype=np.float64)[..., np.newaxis])
    o = np.asarray(offsets, dtype=np.float64)
    return x + o * east, y + o * north
