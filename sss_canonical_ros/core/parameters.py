"""The node's parameters as plain data: names, defaults, ranges, meanings (docs/spec.md section 3).

No ROS import. :class:`Parameters` declares them, typed; the node turns :data:`PARAMETERS`
into ``ParameterDescriptor`` objects, the replayer reads the same names from the node's YAML
file. :func:`validate_parameters` is the one
check both use, so a value the node refuses is refused by the replayer too, with the same words.
"""

from __future__ import annotations

import math
import re
import typing
from collections.abc import Mapping
from dataclasses import Field, dataclass, field, fields
from enum import Enum
from typing import Any

from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.enums import AltitudeSource, AltitudeType, InputLayout, Law, PoseType
from sss_canonical_ros.core.spelling import did_you_mean
from sss_canonical_ros.errors import ConfigError

__all__ = [
    "DEFAULTS",
    "NODE_NAME",
    "PARAMETERS",
    "TF_FRAME_NAME",
    "ParameterSpec",
    "ParameterValue",
    "Parameters",
    "config_from_parameters",
    "validate_parameters",
]

NODE_NAME = "sss_canonical"


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its type, default, inclusive range or choices, and what it means."""

    name: str
    type: type
    default: ParameterValue
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    transform: bool = False  # a CanonicalConfig field
    pattern: str | None = None  # a free string must match this (re.fullmatch)
    pattern_words: str = "a string"  # what the pattern means, for the refusal

    def check(self, value: object) -> float | int | str | bool:
        """``value`` converted to this parameter's type, or ConfigError saying why not."""
        name = self.name
        if self.type is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{name} must be true or false, got {value!r}")
            return value
        if self.type is str:
            if self.choices is None:
                if not isinstance(value, str) or (
                    self.pattern is not None and not re.fullmatch(self.pattern, value)
                ):
                    raise ConfigError(f"{name} must be {self.pattern_words}, got {value!r}")
                return value
            if not isinstance(value, str) or value not in self.choices:
                raise ConfigError(f"{name} must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        if self.type is int:
            if isinstance(value, float) and not value.is_integer():
                raise ConfigError(f"{name} must be an integer, got {value!r}")
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f"{name} must be finite, got {value!r}")
        if (self.low is not None and value < self.low) or (
            self.high is not None and value > self.high
        ):
            raise ConfigError(f"{name} must be in [{self.low:g}, {self.high:g}], got {value!r}")
        return value


ParameterValue = float | int | str | bool


#: A ROS 2 topic name (relative, absolute or private: ``~/odom``), or empty; the node also
#: checks it by rclpy's own rules (ros/checks.py).
_TOPIC_NAME = r"(|(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*|~)"
#: A TF frame name (tf2 refuses a leading slash): ``map``, ``utm``, ``auv/odom``.
TF_FRAME_NAME = r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*"


def _declare(default: ParameterValue, description: str, low: float | None = None,
             high: float | None = None, *, transform: bool = False,
             pattern: tuple[str, str] | None = None) -> Any:
    """A :class:`Parameters` field: its default, meaning, inclusive range, whether it is a
    :class:`CanonicalConfig` field, and for a free string ``(regular expression, its meaning
    in words)``."""
    meta = {"description": description, "low": low, "high": high, "transform": transform,
            "pattern": pattern}
    return field(default=default, metadata=meta)


@dataclass(frozen=True, kw_only=True)
class Parameters:
    """The node's parameters, checked and typed (docs/spec.md section 3): the one declaration.

    :data:`PARAMETERS` (the ROS descriptors, the replayer's checks, ``--help``) is read from
    these fields. Build one with :meth:`from_mapping`, which checks every value; the object is
    frozen (:meth:`replace` derives a changed copy, checked again).

    >>> p = Parameters.from_mapping({"lambertian_law": "cot", "slant_resolution": 0.02})
    >>> p.lambertian_law is Law.COT, p.config.slant_resolution, p.as_dict()["lambertian_law"]
    (True, 0.02, 'cot')
    """

    slant_resolution: float = _declare(
        0.03, "Slant range per sample, m (sound speed / (2 * sample rate)).", 1e-5, 10.0,
        transform=True)
    first_sample_range: float = _declare(
        0.0, "Slant range at the near edge of sample 0, m (the sonar's blanking or delay).",
        0.0, 1000.0, transform=True)
    ground_resolution: float = _declare(
        0.05, "Ground range per canonical bin, m.", 1e-4, 100.0, transform=True)
    max_ground_range: float = _declare(
        0.0, "Ground range covered per side, m; 0 takes the slant range of the first ping.",
        0.0, 10000.0, transform=True)
    lambertian_law: Law = _declare(
        Law.ADAPTIVE, "Incidence-angle law divided out: none, cos, cos2, cot or adaptive.",
        transform=True)
    beam_correction: bool = _declare(
        True, "Divide by the two-way beam pattern of a uniform line array.", transform=True)
    beam_width_deg: float = _declare(
        60.0, "One-way -3 dB vertical beam width, degrees.", 0.1, 179.9, transform=True)
    depression_deg: float = _declare(
        30.0, "Depression of the beam axis below horizontal, degrees.", 0.0, 90.0,
        transform=True)
    nadir_angle_deg: float = _declare(
        30.0, "Incidence angle below which the seafloor is dropped (nadir zone), degrees.",
        0.0, 89.9, transform=True)
    adaptive_window: int = _declare(
        50, "Pings the adaptive law (lambertian_law: adaptive) learns its angular response "
        "over.", 1, 100000, transform=True)
    altitude_type: AltitudeType = _declare(
        AltitudeType.FLOAT32, "Message type on the altitude topic: float32, float64 "
        "(std_msgs) or range (sensor_msgs/Range).")
    max_altitude_age: float = _declare(
        1.0, "How long the newest altitude may be held for later pings, s.", 0.0, 3600.0)
    altitude_source: AltitudeSource = _declare(
        AltitudeSource.TOPIC_THEN_SONAR, "Where a ping's altitude comes from: topic, sonar "
        "(its first seafloor return) or topic_then_sonar (the sonar's when the topic has "
        "none).")
    sonar_calibration: bool = _declare(
        True, "altitude_source topic_then_sonar: where the topic has an altitude, the sonar's "
        "first-return model learns its factor from it (used where the topic has none).")
    sonar_bridge_time: float = _declare(
        2.0, "The sonar's altitude bridges pings where its first-return pick fails, at most "
        "this long after (live; offline also before) a confident pick, s; 0: never "
        "(core/altitude_bridge.py).", 0.0, 60.0)
    pose_topic: str = _declare(
        "", "Topic of the vehicle's pose (docs/spec.md section 6.1); empty: no pose. Each "
        "canonical ping then carries the pose at its stamp.",
        pattern=(_TOPIC_NAME, "empty or a ROS topic name"))
    pose_type: PoseType = _declare(
        PoseType.ODOMETRY, "Message type on pose_topic: odometry (nav_msgs/Odometry) or "
        "pose_stamped (geometry_msgs/PoseStamped).")
    max_pose_age: float = _declare(
        1.0, "How long the newest pose may be held for later pings, s.", 0.0, 3600.0)
    use_attitude: bool = _declare(
        True, "Tilt each side's beam pattern by the pose's roll (depression - roll on port, "
        "+ roll on starboard) when the pose has an orientation.")
    world_frame: str = _declare(
        "map", "TF frame of the canonical pings' poses when the poses' own frame is not a TF "
        "frame (an XTF's navigation, or a CRS such as EPSG:32619 as frame id; docs/spec.md "
        "section 6.1).", pattern=(TF_FRAME_NAME, "a TF frame name (letters, digits, _ and /, "
                                  "no leading /)"))
    input_layout: InputLayout = _declare(
        InputLayout.ROW, "row: one display row (height 1); rows: height 2, port then "
        "starboard, each near to far.")
    waterfall_height: int = _declare(
        500, "Canonical pings kept in the published waterfall.", 1, 20000)
    waterfall_rate: float = _declare(
        2.0, "Waterfall publication rate when it has changed, Hz.", 0.01, 100.0)
    publish_cloud: bool = _declare(
        True, "Publish each canonical ping as a PointCloud2 on sss/canonical/cloud (live node "
        "only): one point per finite bin at its ground position in the ping's frame.")

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> Parameters:
        """Defaults updated with ``values``, each checked (ConfigError on the first bad one)."""
        merged = validate_parameters(values)
        typed = {name: _TYPES[name](v) if name in _ENUMS else v for name, v in merged.items()}
        return cls(**typed)  # type: ignore[arg-type]  # each value checked above

    def as_dict(self) -> dict[str, ParameterValue]:
        """Plain values by name (enums as their strings), for YAML, JSON and ROS."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}

    def replace(self, **changes: object) -> Parameters:
        """A copy with ``changes``, checked as :meth:`from_mapping` checks."""
        return Parameters.from_mapping({**self.as_dict(), **changes})

    @property
    def config(self) -> CanonicalConfig:
        """The :class:`CanonicalConfig` of the transform fields."""
        return config_from_parameters(self.as_dict())


def _plain(value: object) -> ParameterValue:
    if isinstance(value, Enum):
        return str(value.value)
    assert isinstance(value, (float, int, str, bool))
    return value


_TYPES: dict[str, Any] = typing.get_type_hints(Parameters)
_ENUMS = frozenset(name for name, ty in _TYPES.items() if isinstance(ty, type)
                   and issubclass(ty, Enum))


def _spec(f: Field[Any]) -> ParameterSpec:
    ty = _TYPES[f.name]
    enum = isinstance(ty, type) and issubclass(ty, Enum)
    pattern, words = f.metadata["pattern"] or (None, "a string")
    return ParameterSpec(
        f.name, str if enum else ty, _plain(f.default), f.metadata["description"],
        f.metadata["low"], f.metadata["high"],
        tuple(str(m.value) for m in ty) if enum else None, f.metadata["transform"],
        pattern, words,
    )


#: Every parameter: name, type, default, range or choices, meaning (from :class:`Parameters`).
PARAMETERS: tuple[ParameterSpec, ...] = tuple(_spec(f) for f in fields(Parameters))

_BY_NAME = {p.name: p for p in PARAMETERS}
DEFAULTS: dict[str, ParameterValue] = {p.name: p.default for p in PARAMETERS}


def validate_parameters(values: Mapping[str, object]) -> dict[str, ParameterValue]:
    """Defaults updated with ``values``, every one checked; ConfigError on the first bad one.

    The transform fields are also checked together through :class:`CanonicalConfig`.
    """
    unknown = sorted(set(values) - set(_BY_NAME))
    if unknown:
        named = ", ".join(f"{name}{did_you_mean(name, _BY_NAME)}" for name in unknown)
        raise ConfigError(f"unknown parameter {named}; known: {', '.join(_BY_NAME)}")
    merged = dict(DEFAULTS)
    for name, value in values.items():
        merged[name] = _BY_NAME[name].check(_plain(value) if isinstance(value, Enum) else value)
    config_from_parameters(merged)
    return merged


def config_from_parameters(values: Mapping[str, object]) -> CanonicalConfig:
    """The CanonicalConfig named by the transform fields of ``values`` (defaults for the rest)."""
    given = {p.name: values.get(p.name, p.default) for p in PARAMETERS if p.transform}
    return CanonicalConfig(**given)  # type: ignore[arg-type]  # CanonicalConfig checks each
