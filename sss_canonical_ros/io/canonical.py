"""A survey as chunks of canonical rows with their pings (poses, stamps), for the readers that
use the rows themselves (``mosaic``, ``pairs``) rather than a bag.

The pings come from :class:`~sss_canonical_ros.io.survey.Survey` (altitude and pose association)
and are transformed by the survey's own :class:`~sss_canonical_ros.core.pipeline.PingPipeline`
in the chunks of :mod:`sss_canonical_ros.core.chunks`, the replayer's (``replay.writer``): the
same chunks (one slant resolution and ping width each), the same roll handling, the same refusal
of pings that would make the ground grid too large. So a mosaic shows the rows ``replay`` writes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.chunks import CHUNK, Chunker, PingChunk
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.enums import PingStatus
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.errors import GridError, SssCanonicalError
from sss_canonical_ros.io.survey import Survey, SurveyPing, SurveySource

__all__ = ["CanonicalChunk", "StreamCounts", "canonical_chunks"]


@dataclass(frozen=True)
class CanonicalChunk:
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
    skipped: dict[PingStatus, int] = field(default_factory=dict)
    crs: str = ""
    describe: str = ""


def canonical_chunks(
    source: SurveySource | str | Path,
    *,
    counts: StreamCounts | None = None,
    progress: Callable[[int], None] | None = None,
    chunk: int = CHUNK,
) -> Iterator[CanonicalChunk]:
    """The canonical chunks of one input (``source``: how to read it), in order (module
    docstring); ``chunk`` pings at most in each.

    ``counts`` (when given) is filled as the input is read; ``progress(1)`` after each ping
    read. Bad input raises SssCanonicalError after the chunks read before the fault.
    """
    counts = counts if counts is not None else StreamCounts()
    with Survey(source) as survey:
        counts.describe = survey.describe()

        def refused(pings: int, error: GridError) -> None:  # the replayer's: counted
            reason = PingStatus.OVERSIZED_GRID
            counts.skipped[reason] = counts.skipped.get(reason, 0) + pings

        chunker: Chunker[SurveyPing] = Chunker(survey.pipeline, refused, chunk)

        def canonical(chunks: Iterator[PingChunk[SurveyPing]]) -> Iterator[CanonicalChunk]:
            for c in chunks:
                rows = chunker.canonicalize(c)
                counts.pings_transformed += len(c.pings)
                yield CanonicalChunk(c.pings, c.rows, rows, c.grid, c.slant_resolution,
                                     survey.pipeline.config_for(c.slant_resolution))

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
                yield from canonical(chunker.add(ping))
        except SssCanonicalError:
            yield from canonical(chunker.flush())  # what was read before the fault, then it
            raise
        yield from canonical(chunker.flush())
        counts.crs = survey.crs or counts.crs
