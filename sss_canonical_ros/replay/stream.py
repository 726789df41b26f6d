"""A survey as batches of canonical rows with their pings (poses, stamps), for the commands that
use the rows themselves (``mosaic``, ``pairs``) rather than a bag.

The pings come from :class:`~sss_canonical_ros.io.survey.Survey` (altitude and pose association)
and are transformed by the survey's own :class:`~sss_canonical_ros.core.pipeline.PingPipeline`
in batches, exactly as the replayer's batches (``replay.batches``): same batching (one slant
resolution and ping width per batch), same roll handling, same refusal of pings that would make
the ground grid too large. So a mosaic shows the rows ``replay`` writes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.errors import GridError, SssCanonicalError
from sss_canonical_ros.io.survey import Survey, SurveyPing, SurveySource
from sss_canonical_ros.replay.batches import BATCH

__all__ = ["CanonicalBatch", "StreamCounts", "canonical_batches"]


@dataclass(frozen=True)
class CanonicalBatch:
    """Consecutive ok pings of one input, their raw and canonical rows, and the ground grid."""

    pings: list[SurveyPing]
    raw: np.ndarray
    """``(N, 2n)`` display rows as read."""
    canonical: np.ndarray
    """``(N, 2m)`` float32 canonical rows (docs/spec.md sections 1, 2)."""
    grid: GroundGrid
    slant_resolution: float
    config: CanonicalConfig
    """The transform's configuration for these pings (``PingPipeline.config_for``)."""

    @property
    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y, heading_deg)`` ``(N,)`` of the pings, NaN where a ping has no pose."""
        x = np.array([p.pose.x if p.has_pose else math.nan for p in self.pings])
        y = np.array([p.pose.y if p.has_pose else math.nan for p in self.pings])
        h = np.array([p.pose.heading_deg if p.has_pose else math.nan for p in self.pings])
        return x, y, h


@dataclass
class StreamCounts:
    """What one input gave: pings read, transformed, with a pose, skipped by reason; its CRS."""

    pings_read: int = 0
    pings_transformed: int = 0
    pings_with_pose: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    crs: str = ""
    describe: str = ""


class _Batcher:
    """Ok pings gathered into batches as the replayer gathers them, then transformed."""

    def __init__(self, survey: Survey, counts: StreamCounts, size: int) -> None:
        self.survey, self.counts, self.size = survey, counts, size
        self.pending: list[SurveyPing] = []
        self.key: tuple | None = None

    def add(self, ping: SurveyPing) -> Iterator[CanonicalBatch]:
        k = (ping.row.shape[0], ping.row.dtype, ping.slant_resolution)
        if k != self.key and self.pending:
            yield from self.flush()
        self.key = k
        self.pending.append(ping)
        if len(self.pending) >= self.size:
            yield from self.flush()

    def flush(self) -> Iterator[CanonicalBatch]:
        todo, self.pending = self.pending, []
        if not todo:
            return
        pipeline = self.survey.pipeline
        dr = todo[0].slant_resolution
        assert dr is not None  # set for every ok ping
        try:
            grid = pipeline.transforms.grid_for(todo[0].row.shape[0] // 2, dr)
        except GridError:  # as the replayer: refused and counted, the grid stays free
            self.counts.skipped["oversized_grid"] = (
                self.counts.skipped.get("oversized_grid", 0) + len(todo))
            return
        rows = np.stack([p.row for p in todo])
        alts = np.fromiter((p.altitude for p in todo), dtype=np.float64, count=len(todo))
        roll = np.fromiter((p.roll_deg for p in todo), dtype=np.float64, count=len(todo))
        canonical = pipeline.canonicalize(rows, alts, dr, roll if roll.any() else None)
        self.counts.pings_transformed += len(todo)
        yield CanonicalBatch(todo, rows, canonical, grid, float(dr), pipeline.config_for(dr))


def canonical_batches(
    source: SurveySource | str | Path,
    *,
    counts: StreamCounts | None = None,
    progress: Callable[[int], None] | None = None,
    batch: int = BATCH,
) -> Iterator[CanonicalBatch]:
    """The canonical batches of one input (``source``: how to read it), in order (module
    docstring).

    ``counts`` (when given) is filled as the input is read; ``progress(1)`` after each ping
    read. Bad input raises SssCanonicalError after the batches read before the fault.
    """
    counts = counts if counts is not None else StreamCounts()
    with Survey(source) as survey:
        counts.describe = survey.describe()
        batcher = _Batcher(survey, counts, batch)
        try:
            for ping in survey:
                counts.pings_read += 1
                if progress is not None:
                    progress(1)
                if not ping.ok:
                    counts.skipped[ping.reason] = counts.skipped.get(ping.reason, 0) + 1
                    continue
                counts.pings_with_pose += ping.has_pose
                if ping.has_pose and not counts.crs:
                    counts.crs = survey.crs
                yield from batcher.add(ping)
        except SssCanonicalError:
            yield from batcher.flush()  # what was read before the fault, then the fault
            raise
        yield from batcher.flush()
        counts.crs = survey.crs or counts.crs
