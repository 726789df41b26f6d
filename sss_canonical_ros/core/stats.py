"""Counters behind the node's ``/diagnostics``: pings in, out, skipped by reason, timing.

No ROS import. Counts are totals since start; the status level judges the period since the
previous report: ``error`` when pings came in but none got through, ``warn`` when some were
skipped, ``ok`` otherwise (also when no ping came in: a silent sonar is not the node's fault).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sss_canonical_ros.core.enums import SKIP_REASONS, DiagnosticLevel, PingStatus

__all__ = ["SKIP_REASONS", "PingStats", "StatsReport"]


@dataclass(frozen=True)
class StatsReport:
    """One diagnostics report: ``level`` (ok, warn, error), a one-line ``message``, key-values."""

    level: DiagnosticLevel
    message: str
    values: dict[str, str]


@dataclass
class PingStats:
    """Running counts of one node; :meth:`report` reads them and starts a new period."""

    pings_in: int = 0
    pings_out: int = 0
    altitudes_in: int = 0
    altitudes_refused: int = 0  # stamped too far in the future (core.altitude.FUTURE_TOLERANCE)
    altitudes_from_sonar: int = 0  # pings whose altitude came from the sonar's own estimate
    altitudes_bridged: int = 0  # ... predicted over a failed pick (core.altitude_bridge)
    skipped: dict[PingStatus, int] = field(
        default_factory=lambda: dict.fromkeys(SKIP_REASONS, 0))
    altitude_age: float = math.nan  # s, of the last ping that got an altitude
    altitude: float = math.nan  # m, likewise
    last_skip: str = ""  # why the last skipped ping was skipped, in words
    poses_in: int = 0  # pose messages received (pose_topic set)
    poses_ignored: int = 0  # pose messages not used: undecodable, or in another frame
    pings_without_pose: int = 0  # canonical pings published without a pose (pose_topic set)
    pose_age: float = math.nan  # s, of the last ping that got a pose
    _period_in: int = 0
    _period_out: int = 0
    _period_time_sum: float = 0.0
    _period_time_max: float = 0.0

    def count_in(self) -> None:
        """One ping arrived."""
        self.pings_in += 1
        self._period_in += 1

    def count_altitude(self, accepted: bool = True) -> None:
        """One altitude message arrived (``accepted`` False: refused by the altitude buffer)."""
        self.altitudes_in += 1
        self.altitudes_refused += not accepted

    def count_out(
        self, seconds: float, altitude: float, altitude_age: float, from_sonar: bool = False,
        bridged: bool = False,
    ) -> None:
        """One canonical row published, after ``seconds`` of processing."""
        self.pings_out += 1
        self.altitudes_from_sonar += from_sonar
        self.altitudes_bridged += bridged
        self._period_out += 1
        self._period_time_sum += seconds
        self._period_time_max = max(self._period_time_max, seconds)
        self.altitude, self.altitude_age = altitude, altitude_age

    def count_pose(self, used: bool = True) -> None:
        """One pose message arrived (``used``: it went into the pose buffer)."""
        self.poses_in += 1
        self.poses_ignored += not used

    def count_ping_pose(self, has_pose: bool, age: float) -> None:
        """A published canonical ping had a pose ``age`` s old, or none (docs/spec.md 6.1)."""
        if has_pose:
            self.pose_age = age
        else:
            self.pings_without_pose += 1

    def count_skip(self, reason: PingStatus, detail: str = "") -> None:
        """One ping skipped for ``reason`` (one of :data:`SKIP_REASONS`)."""
        if reason not in self.skipped:
            raise ValueError(
                f"skip reason must be one of {', '.join(SKIP_REASONS)}, got {str(reason)!r}"
            )
        self.skipped[PingStatus(reason)] += 1
        self.last_skip = f"{reason}: {detail}" if detail else reason

    @property
    def total_skipped(self) -> int:
        """Pings skipped since start, any reason."""
        return sum(self.skipped.values())

    def report(self) -> StatsReport:
        """The status of the period since the last report, with the totals; starts a new period."""
        n_in, n_out = self._period_in, self._period_out
        mean_ms = 1e3 * self._period_time_sum / n_out if n_out else math.nan
        max_ms = 1e3 * self._period_time_max if n_out else math.nan
        if n_in and not n_out:
            level, message = DiagnosticLevel.ERROR, f"no ping got through ({self.last_skip})"
        elif n_in > n_out:
            level = DiagnosticLevel.WARN
            message = f"skipped {n_in - n_out} of {n_in} pings ({self.last_skip})"
        elif n_in:
            level, message = DiagnosticLevel.OK, f"{n_out} pings processed"
        else:
            level, message = DiagnosticLevel.OK, "no pings received"
        values = {
            "pings_in": str(self.pings_in),
            "pings_out": str(self.pings_out),
            "altitudes_in": str(self.altitudes_in),
            "altitudes_refused": str(self.altitudes_refused),
            "altitudes_from_sonar": str(self.altitudes_from_sonar),
            "altitudes_bridged": str(self.altitudes_bridged),
            **{f"skipped_{reason}": str(count) for reason, count in self.skipped.items()},
            "altitude_m": f"{self.altitude:.3f}",
            "altitude_age_s": f"{self.altitude_age:.3f}",
            "processing_time_ms_mean": f"{mean_ms:.3f}",
            "processing_time_ms_max": f"{max_ms:.3f}",
            "last_skip": self.last_skip,
            "poses_in": str(self.poses_in),
            "poses_ignored": str(self.poses_ignored),
            "pings_without_pose": str(self.pings_without_pose),
            "pose_age_s": f"{self.pose_age:.3f}",
        }
        self._period_in = self._period_out = 0
        self._period_time_sum = self._period_time_max = 0.0
        return StatsReport(level, message, values)
