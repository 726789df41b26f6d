"""What a replay did: :class:`ReplaySummary`, and the two ways a replay ends early."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sss_canonical_ros.core.enums import SKIP_REASONS, PingStatus
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.render.table import fields

__all__ = [
    "CANONICAL_POSE_TOPIC",
    "CANONICAL_TOPIC",
    "POSE_METADATA_KEY",
    "WATERFALL_TOPIC",
    "ReplayIncomplete",
    "ReplayInterrupted",
    "ReplaySummary",
]

CANONICAL_TOPIC = "/sss/canonical"
CANONICAL_POSE_TOPIC = "/sss/canonical_pose"
#: The canonical bag's ``custom_data`` key for its poses' CRS and TF frame (JSON: ``crs``,
#: ``frame_id``; docs/spec.md section 6.1).
POSE_METADATA_KEY = "sss_canonical.pose"
WATERFALL_TOPIC = "/sss/waterfall"


@dataclass
class ReplaySummary:
    """What a replay did: counts, outputs, time split (s), and where it stopped if it did."""

    source: str = ""
    output: str = ""
    pings_read: int = 0
    pings_written: int = 0
    skipped: dict[PingStatus, int] = field(
        default_factory=lambda: dict.fromkeys(SKIP_REASONS, 0))
    waterfall_frames: int = 0
    sonar_altitudes: int = 0  # pings whose altitude came from the sonar (altitude_source)
    topic_altitudes: int = 0  # ... from the altitude topic (or the XTF's recorded altitude)
    bridged_altitudes: int = 0  # sonar altitudes bridged over a failed pick (of sonar_altitudes)
    parameters: str = ""  # the sonar and method parameters in use, and where each came from
    pose_source: bool = False  # the input gives poses (XTF records, or a pose topic)
    pings_without_pose: int = 0  # canonical pings written without a pose (pose source only)
    poses_written: int = 0  # on /sss/canonical_pose
    crs: str = ""  # the poses' CRS or frame
    pose_ignored: int = 0  # pose samples not used (another frame, or undecodable)
    files: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    refusals: dict[PingStatus, str] = field(default_factory=dict)  # reason -> first detail
    seconds: dict[str, float] = field(
        default_factory=lambda: {"decode": 0.0, "transform": 0.0, "write": 0.0}
    )
    total_seconds: float = 0.0
    messages_read: int = 0
    error: str | None = None

    def lines(self) -> list[str]:
        """The summary as printed: one aligned ``name  value`` line per fact."""
        skipped = sum(self.skipped.values())
        reasons = ", ".join(f"{k} {v}" for k, v in self.skipped.items() if v)
        rate = self.pings_read / self.total_seconds if self.total_seconds > 0 else math.nan
        split = ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items())
        outputs = f"{CANONICAL_TOPIC} {self.pings_written} messages"
        if self.waterfall_frames:
            outputs += f", {WATERFALL_TOPIC} {self.waterfall_frames} frames"
        out = fields([
            ("input", self.source),
            ("pings", f"read {self.pings_read}, written {self.pings_written}, skipped {skipped}"
             + (f" ({reasons})" if reasons else "")),
            ("output", f"{self.output}: {outputs}"),
            *([("params", self.parameters)] if self.parameters else []),
            *([("altitude", f"recorded on {self.topic_altitudes} pings, from the sonar on "
                            f"{self.sonar_altitudes}" + (
                                f" ({self.bridged_altitudes} bridged over failed picks)"
                                if self.bridged_altitudes else ""))]
              if self.sonar_altitudes or self.topic_altitudes else []),
            *([("pose", self._pose_value())] if self.pose_source else []),
            *(("wrote", f) for f in self.files),
            *(("note", n) for n in self.notes),
            *(("refused", f"{k}: {v}") for k, v in self.refusals.items()),
            ("time", f"{self.total_seconds:.2f} s, {rate:.0f} pings/s ({split})"),
        ])
        if self.error:
            out.append(f"stopped after {self.messages_read} input messages: {self.error}")
        return out


    def _pose_value(self) -> str:
        ignored = f", {self.pose_ignored} pose samples ignored" if self.pose_ignored else ""
        return (f"{CANONICAL_POSE_TOPIC} {self.poses_written} messages in "
                f"{self.crs or '(no pose read)'}, {self.pings_without_pose} canonical pings "
                f"without pose{ignored}")


class ReplayIncomplete(SssCanonicalError):
    """The input failed part-way; :attr:`summary` says what was written before."""

    def __init__(self, summary: ReplaySummary) -> None:
        super().__init__(summary.error)
        self.summary = summary


class ReplayInterrupted(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM, SIGHUP: replay/signals.py): the outputs were closed (a
    valid bag); :attr:`summary` says what they hold, :attr:`signum` which signal it was."""

    def __init__(self, summary: ReplaySummary, signum: int = 2) -> None:
        super().__init__("interrupted")
        self.summary = summary
        self.signum = int(signum)
