"""The node's interface as plain data (no rclpy): topics, their default QoS, the QoS policies
that ``qos_overrides`` parameters can change, and the text of ``sss_canonical_node --help``
(docs/spec.md section 3).

The node builds its publishers and subscriptions from :data:`TOPICS`, so the help text and the
node cannot disagree.

>>> [t.name for t in TOPICS if t.direction is Direction.IN]
['sss/raw', 'altitude']
>>> TOPICS[0].override_parameter("durability", namespace="/auv")
'qos_overrides./auv/sss/raw.subscription.durability'
>>> wants_help(["--help"]), wants_help(["--ros-args", "-p", "x:=--help"]), wants_help([])
(True, False, False)
"""

from __future__ import annotations

import enum
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

from sss_canonical_ros.core.parameters import NODE_NAME, PARAMETERS, ParameterSpec

__all__ = [
    "OVERRIDABLE_POLICIES",
    "TOPICS",
    "Direction",
    "QosDefaults",
    "Topic",
    "parameter_table",
    "topic",
    "usage",
    "wants_help",
]

#: The QoS policies a ``qos_overrides.<topic>.<publisher|subscription>.<policy>`` parameter
#: changes at start (rclpy ``QoSOverridingOptions``; its default set lacks durability).
OVERRIDABLE_POLICIES: tuple[str, ...] = ("reliability", "durability", "history", "depth")
#: The values each enumerated policy accepts.
POLICY_VALUES: dict[str, tuple[str, ...]] = {
    "reliability": ("reliable", "best_effort", "system_default"),
    "durability": ("volatile", "transient_local", "system_default"),
    "history": ("keep_last", "keep_all", "system_default"),
}


class Direction(enum.Enum):
    """Whether the node subscribes to a topic (in) or publishes it (out)."""

    IN = "in"
    OUT = "out"

    @property
    def entity(self) -> str:
        """The word rclpy uses in QoS override names."""
        return "subscription" if self is Direction.IN else "publisher"


@dataclass(frozen=True)
class QosDefaults:
    """A topic's QoS when no override is given."""

    reliability: str
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def describe(self) -> str:
        """``best_effort, volatile, keep_last 50``."""
        return f"{self.reliability}, {self.durability}, {self.history} {self.depth}"


#: Inputs: sensor-data QoS (best effort, volatile), but 50 deep instead of 5, so that a stall of
#: the node's process (a busy CPU) up to 0.5 s at 100 Hz loses no ping.
INPUT = QosDefaults("best_effort", depth=50)
#: Outputs: reliable, volatile, the last 10 kept for a slow subscriber.
OUTPUT = QosDefaults("reliable", depth=10)


@dataclass(frozen=True)
class Topic:
    """One topic of the node (relative names follow the namespace and remappings)."""

    name: str
    direction: Direction
    message: str
    qos: QosDefaults
    meaning: str
    overridable: bool = True

    def override_parameter(self, policy: str, namespace: str = "/") -> str:
        """The parameter overriding ``policy`` for this topic in ``namespace`` (no remapping)."""
        if self.name.startswith("/"):
            resolved = self.name
        else:
            resolved = f"{namespace.rstrip('/')}/{self.name}"
        return f"qos_overrides.{resolved}.{self.direction.entity}.{policy}"


TOPICS: tuple[Topic, ...] = (
    Topic("sss/raw", Direction.IN, "sensor_msgs/msg/Image", INPUT,
          "one ping: a display row (port far to near, starboard near to far)"),
    Topic("altitude", Direction.IN, "std_msgs/msg/Float32 | Float64 | sensor_msgs/msg/Range",
          INPUT, "altitude above the seafloor, m (altitude_type)"),
    Topic("sss/canonical", Direction.OUT, "sensor_msgs/msg/Image", OUTPUT,
          "32FC1 canonical row per ping, the input's header, NaN where no data"),
    Topic("sss/canonical/cloud", Direction.OUT, "sensor_msgs/msg/PointCloud2", OUTPUT,
          "the canonical row as points in the ping's frame (x forward, y port, z up): each "
          "finite bin at (0, ground range, -altitude) with its intensity (publish_cloud)"),
    Topic("sss/waterfall", Direction.OUT, "sensor_msgs/msg/Image", OUTPUT,
          "mono8 picture of the last waterfall_height rows, newest in row 0"),
    Topic("sss/altitude_estimate", Direction.OUT, "sensor_msgs/msg/Range", OUTPUT,
          "the sonar's own altitude per ping (altitude_source sonar or topic_then_sonar)"),
    Topic("sss/canonical_pose", Direction.OUT, "geometry_msgs/msg/PoseStamped", OUTPUT,
          "each canonical ping's pose at its stamp, frame = the poses' (pose_topic set; "
          "the pose_topic input takes the input QoS)"),
    Topic("/diagnostics", Direction.OUT, "diagnostic_msgs/msg/DiagnosticArray", OUTPUT,
          "1 Hz status: pings in, out, skipped by reason; altitude age; time per ping",
          overridable=False),
)


def topic(name: str) -> Topic:
    """The entry of :data:`TOPICS` named ``name``."""
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError(name)


def wants_help(argv: Sequence[str]) -> bool:
    """Whether the command line before ``--ros-args`` asks for ``-h``/``--help``."""
    own = list(argv)
    if "--ros-args" in own:
        own = own[: own.index("--ros-args")]
    return "-h" in own or "--help" in own


def _parameter_line(spec: ParameterSpec) -> list[str]:
    if spec.choices:
        allowed = "one of " + ", ".join(spec.choices)
    elif spec.type is bool:
        allowed = "true or false"
    elif spec.low is not None and spec.high is not None:
        allowed = f"{spec.type.__name__} in [{spec.low:g}, {spec.high:g}]"
    else:
        allowed = spec.type.__name__
    default = str(spec.default).lower() if spec.type is bool else f"{spec.default}"
    head = f"  {spec.name} (default {default}; {allowed})"
    body = textwrap.wrap(spec.description, 88, initial_indent=" " * 6,
                         subsequent_indent=" " * 6)
    return [head, *body]


def parameter_table() -> str:
    """The parameter table of docs/node.md (Markdown), one row per :data:`PARAMETERS` entry:
    name, type, default, range or choices, meaning (test_node_docs.py holds the page to it).

    >>> parameter_table().splitlines()[2]  # doctest: +ELLIPSIS
    '| `slant_resolution` | float | `0.03` | [1e-05, 10] | Slant range per sample, m ...'
    """
    rows = ["| name | type | default | range / choices | meaning |", "|---|---|---|---|---|"]
    for spec in PARAMETERS:
        if spec.type is bool:
            default, allowed = str(spec.default).lower(), "true, false"
        elif spec.choices:
            default, allowed = f"{spec.default}", ", ".join(spec.choices)
        elif spec.low is not None and spec.high is not None:
            default, allowed = repr(spec.default), f"[{spec.low:g}, {spec.high:g}]"
        else:
            default, allowed = f"{spec.default}" or '""', ""
        meaning = spec.description.replace("|", "\\|")
        rows.append(f"| `{spec.name}` | {spec.type.__name__} | `{default}` | {allowed} | "
                    f"{meaning} |".replace(" |  |", " | |"))
    return "\n".join(rows)


def usage(prog: str = "sss_canonical_node") -> str:
    """The text of ``sss_canonical_node --help``."""
    lines = [
        f"usage: {prog} [-h] [--ros-args [-r __ns:=/NS] [-r FROM:=TO] [-p NAME:=VALUE]",
        "                          [--params-file FILE.yaml] ...]",
        "",
        f"The ROS 2 node '{NODE_NAME}': sidescan pings in, canonical pings (beam pattern and "
        "incidence",
        "law divided out, slant to ground range onto a fixed grid, nadir removed), a waterfall "
        "and",
        "diagnostics out. ROS arguments after --ros-args start it; -h/--help only prints this.",
        "",
        "topics (relative names follow the namespace and remappings):",
    ]
    width = max(len(t.name) for t in TOPICS)
    for t in TOPICS:
        lines.append(f"  {t.direction.value:<3} {t.name:<{width}}  {t.message}")
        lines.append(f"      {t.meaning}")
        lines.append(f"      QoS {t.qos.describe()}"
                     + ("" if t.overridable else " (fixed)"))
    lines += ["", "parameters (-p NAME:=VALUE; also changeable at run time with ros2 param set):"]
    for spec in PARAMETERS:
        lines += _parameter_line(spec)
    policies = ", ".join(OVERRIDABLE_POLICIES)
    lines += [
        "",
        "QoS overrides (read at start only), with the topic's resolved name:",
        "  qos_overrides.<resolved topic>.<subscription|publisher>.<policy>:=<value>",
        f"  policies: {policies}",
        *(f"    {p}: {' | '.join(v)}" for p, v in POLICY_VALUES.items()),
        "    depth: an integer >= 1 (with history keep_last)",
        "  the names for the node in namespace /NS (a remapped topic goes by its new name:",
        "  with -r sss/raw:=/sonar/raw it is qos_overrides./sonar/raw.subscription.<policy>):",
    ]
    for t in TOPICS:
        if t.overridable:
            lines.append(f"    {t.override_parameter('<policy>', '/NS')}")
    lines += [
        "",
        "example:",
        f"  {prog} --ros-args -r __ns:=/auv -p slant_resolution:=0.05 \\",
        "    -p qos_overrides./auv/sss/waterfall.publisher.durability:=transient_local",
        "",
        "Exit codes: 0 after SIGINT/SIGTERM or -h/--help; 1 when start parameters or QoS",
        "overrides are refused (the reason is logged).",
    ]
    return "\n".join(lines)
