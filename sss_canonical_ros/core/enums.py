"""The closed sets of the package, as enums: its parameters' choices (docs/spec.md section 3),
what became of a ping and of its pose, and the level of a diagnostics report.

Each is a ``str`` enum: a member equals its value (``Law.COS2 == "cos2"``), prints as it, and
goes into JSON and ROS parameters as the plain string (YAML wants ``str(member)``: a safe
dumper knows no enum).

>>> Law("cos2") is Law.COS2, str(Law.COS2), AltitudeSource.SONAR == "sonar"
(True, 'cos2', True)
>>> f"{PingStatus.NO_ALTITUDE}", [str(r) for r in SKIP_REASONS][:2]
('no_altitude', ['bad_message', 'no_altitude'])
"""

from __future__ import annotations

from enum import Enum

__all__ = [
    "SKIP_REASONS",
    "AltitudeSource",
    "AltitudeType",
    "DiagnosticLevel",
    "FirstReturnKind",
    "FirstReturnStatus",
    "InputLayout",
    "Law",
    "PingStatus",
    "PoseStatus",
    "PoseType",
    "StrEnum",
    "TerrainFallback",
    "VerticalReference",
]


class StrEnum(str, Enum):
    """A ``str`` enum that formats as its value on every Python (3.10 has no StrEnum)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """Every member's value, in declaration order."""
        return tuple(m.value for m in cls)


class Law(StrEnum):
    """The incidence-angle law divided out (docs/spec.md section 1)."""

    NONE = "none"
    COS = "cos"
    COS2 = "cos2"
    COT = "cot"
    ADAPTIVE = "adaptive"  # learnt online from the data (core/adaptive.py)

    @property
    def fixed(self) -> bool:
        """True for the laws given by a formula (all but ``adaptive``)."""
        return self is not Law.ADAPTIVE


class AltitudeSource(StrEnum):
    """Where a ping's altitude comes from (parameter ``altitude_source``)."""

    TOPIC = "topic"  # the altitude topic (or the XTF's recorded altitude), associated by stamp
    SONAR = "sonar"  # the sonar's own first seafloor return (core/bottom.py)
    TOPIC_THEN_SONAR = "topic_then_sonar"  # the topic's, the sonar's where the topic has none


class AltitudeType(StrEnum):
    """Message type on the altitude topic (parameter ``altitude_type``)."""

    FLOAT32 = "float32"  # std_msgs/msg/Float32, no header: stamped on arrival
    FLOAT64 = "float64"  # std_msgs/msg/Float64, likewise
    RANGE = "range"  # sensor_msgs/msg/Range, stamped by its header


class InputLayout(StrEnum):
    """How a raw ping Image holds the two sides (parameter ``input_layout``)."""

    ROW = "row"  # height 1, one display row (docs/spec.md section 2)
    ROWS = "rows"  # height 2: port near to far, then starboard near to far


class PoseType(StrEnum):
    """Message type on the pose topic (parameter ``pose_type``, docs/spec.md section 6.1)."""

    ODOMETRY = "odometry"  # nav_msgs/msg/Odometry
    POSE_STAMPED = "pose_stamped"  # geometry_msgs/msg/PoseStamped


class FirstReturnKind(StrEnum):
    """How a sonar's first seafloor return relates to its altitude (core/bottom.py)."""

    BEAM_EDGE = "beam_edge"  # no echo at nadir: the beam's lower edge, h = r * sin(edge)
    NADIR = "nadir"  # a specular spike at nadir: the beam sees it, h = r
    CALIBRATED = "calibrated"  # h = r * the median ratio to a recorded altitude


class FirstReturnStatus(StrEnum):
    """Whether one ping's first seafloor return counted in the sonar's altitude
    (core/bottom.py); where it did not, an earlier estimate may be held."""

    OK = "ok"
    NO_RETURN = "no_return"  # no return on either side
    SIDES_DISAGREE = "sides_disagree"  # port and starboard disagree
    OUTLIER = "outlier"  # a jump from the running median (a target in the water column)


class PingStatus(StrEnum):
    """What became of a ping: ``ok`` (it is transformed) or why it is skipped. The skip reasons
    are the ones ``/diagnostics``, the replay summary and the manifests count (docs/spec.md
    section 3)."""

    OK = "ok"
    BAD_MESSAGE = "bad_message"  # the message (or XTF packet) is not a ping the core can take
    NO_ALTITUDE = "no_altitude"  # no altitude sample at or before the ping's stamp
    STALE_ALTITUDE = "stale_altitude"  # the newest is older than max_altitude_age
    INVALID_ALTITUDE = "invalid_altitude"  # the newest is a gap (not finite, out of range)
    NO_SONAR_ALTITUDE = "no_sonar_altitude"  # the sonar's own estimate has none (core/bottom.py)
    OVERSIZED_GRID = "oversized_grid"  # it would fix a grid beyond MAX_BINS_PER_SIDE

    @property
    def skipped(self) -> bool:
        """True for every status but ``ok``."""
        return self is not PingStatus.OK


#: Why a ping is not turned into a canonical row, in the order summaries list them.
SKIP_REASONS: tuple[PingStatus, ...] = tuple(s for s in PingStatus if s.skipped)


class PoseStatus(StrEnum):
    """Whether a ping has a pose (docs/spec.md section 6.1); a ping without one is still
    transformed, level."""

    OK = "ok"
    NO_POSE = "no_pose"  # no pose sample at or before the ping's stamp (or no pose source)
    STALE_POSE = "stale_pose"  # the newest is older than max_pose_age


class DiagnosticLevel(StrEnum):
    """The level of a ``/diagnostics`` report (core/stats.py)."""

    OK = "ok"  # every ping of the period got through (or none came)
    WARN = "warn"  # some were skipped
    ERROR = "error"  # pings came and none got through


class VerticalReference(StrEnum):
    """Where the sonar's height comes from over a DEM (parameter ``vertical_reference``,
    docs/terrain.md)."""

    ALTITUDE = "altitude"  # the DEM under the sonar plus the ping's altitude (no depth sensor)
    POSE = "pose"  # the pose's z, an elevation in the DEM's vertical datum (m, up positive)


class TerrainFallback(StrEnum):
    """Why a ping got the flat model instead of the DEM's terrain (core/terrain_transform.py)."""

    NO_DEM = "no_dem"  # no DEM was given (or it could not be read)
    NO_POSE = "no_pose"  # no position or heading: the beam plane cannot be placed
    OUTSIDE_DEM = "outside_dem"  # the DEM has no elevation under the sonar
    NO_HEIGHT = "no_height"  # vertical_reference pose without a finite z, or no altitude
    BELOW_SEAFLOOR = "below_seafloor"  # the sonar is not above the DEM at nadir
