"""The closed sets of the package's parameters, as enums (docs/spec.md section 3).

Each is a ``str`` enum: a member equals its value (``Law.COS2 == "cos2"``), prints as it, and
goes into YAML, JSON and ROS parameters as the plain string.

>>> Law("cos2") is Law.COS2, str(Law.COS2), AltitudeSource.SONAR == "sonar"
(True, 'cos2', True)
"""

from __future__ import annotations

from enum import Enum

__all__ = ["AltitudeSource", "AltitudeType", "FirstReturnKind", "InputLayout", "Law",
           "PoseType", "TerrainFallback", "VerticalReference"]


class _StrEnum(str, Enum):
    """A ``str`` enum that formats as its value on every Python (3.10 has no StrEnum)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """Every member's value, in declaration order."""
        return tuple(m.value for m in cls)


class Law(_StrEnum):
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


class AltitudeSource(_StrEnum):
    """Where a ping's altitude comes from (parameter ``altitude_source``)."""

    TOPIC = "topic"  # the altitude topic (or the XTF's recorded altitude), associated by stamp
    SONAR = "sonar"  # the sonar's own first seafloor return (core/bottom.py)
    TOPIC_THEN_SONAR = "topic_then_sonar"  # the topic's, the sonar's where the topic has none


class AltitudeType(_StrEnum):
    """Message type on the altitude topic (parameter ``altitude_type``)."""

    FLOAT32 = "float32"  # std_msgs/msg/Float32, no header: stamped on arrival
    FLOAT64 = "float64"  # std_msgs/msg/Float64, likewise
    RANGE = "range"  # sensor_msgs/msg/Range, stamped by its header


class InputLayout(_StrEnum):
    """How a raw ping Image holds the two sides (parameter ``input_layout``)."""

    ROW = "row"  # height 1, one display row (docs/spec.md section 2)
    ROWS = "rows"  # height 2: port near to far, then starboard near to far


class PoseType(_StrEnum):
    """Message type on the pose topic (parameter ``pose_type``, docs/spec.md section 6.1)."""

    ODOMETRY = "odometry"  # nav_msgs/msg/Odometry
    POSE_STAMPED = "pose_stamped"  # geometry_msgs/msg/PoseStamped


class FirstReturnKind(_StrEnum):
    """How a sonar's first seafloor return relates to its altitude (core/bottom.py)."""

    BEAM_EDGE = "beam_edge"  # no echo at nadir: the beam's lower edge, h = r * sin(edge)
    NADIR = "nadir"  # a specular spike at nadir: the beam sees it, h = r
    CALIBRATED = "calibrated"  # h = r * the median ratio to a recorded altitude


class VerticalReference(_StrEnum):
    """Where the sonar's height comes from over a DEM (parameter ``vertical_reference``,
    docs/terrain.md)."""

    ALTITUDE = "altitude"  # the DEM under the sonar plus the ping's altitude (no depth sensor)
    POSE = "pose"  # the pose's z, an elevation in the DEM's vertical datum (m, up positive)


class TerrainFallback(_StrEnum):
    """Why a ping got the flat model instead of the DEM's terrain (core/terrain_transform.py)."""

    NO_DEM = "no_dem"  # no DEM was given (or it could not be read)
    NO_POSE = "no_pose"  # no position or heading: the beam plane cannot be placed
    OUTSIDE_DEM = "outside_dem"  # the DEM has no elevation under the sonar
    NO_HEIGHT = "no_height"  # vertical_reference pose without a finite z, or no altitude
    BELOW_SEAFLOOR = "below_seafloor"  # the sonar is not above the DEM at nadir
