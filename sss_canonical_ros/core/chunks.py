"""Consecutive pings gathered into chunks that the core transforms at once.

A *chunk* is at most :data:`CHUNK` consecutive pings of one row width, sample type and slant
resolution (the pipeline's decision), stacked into one ``(N, 2n)`` array with their ``(N,)``
altitudes and rolls: the core gives a chunk the same rows, bit for bit, as its pings one by
one, many times faster. The replayer (``replay.writer``) and the readers of canonical rows
(``io.canonical``: mosaic, pairs) gather their pings here, so they transform the same chunks.

The first chunk fixes the run's ground grid (docs/spec.md section 1). A chunk whose pings
would fix a grid beyond ``MAX_BINS_PER_SIDE`` is refused and counted as ``oversized_grid``,
and the grid stays free for the next pings of a sane size.

No ROS import, no I/O.

>>> from typing import NamedTuple
>>> class Ping(NamedTuple):
...     row: np.ndarray
...     altitude: float
...     roll_deg: float
...     slant_resolution: float | None
>>> pipe = PingPipeline({"slant_resolution": 0.05, "ground_resolution": 0.1})
>>> chunker = Chunker(pipe, refused=lambda n, e: None, size=2)
>>> pings = [Ping(np.ones(400), 5.0, 0.0, 0.05) for _ in range(3)]
>>> [len(c.pings) for p in pings for c in chunker.add(p)], [len(c.pings) for c in chunker.flush()]
([2], [1])
>>> chunk = Chunker(pipe, refused=lambda n, e: None).close(pings)
>>> chunk.rows.shape, chunk.rolls, chunker.canonicalize(chunk).shape
((3, 400), None, (3, 200))
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

import numpy as np

from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.errors import GridError

__all__ = ["CHUNK", "Chunker", "ChunkPing", "PingChunk"]

#: Pings transformed per call of the core.
CHUNK = 256


class ChunkPing(Protocol):
    """What a ping needs to be chunked: its display row and the pipeline's decision."""

    @property
    def row(self) -> np.ndarray:
        """``(2n,)`` display row, in its native sample type."""

    @property
    def altitude(self) -> float:
        """m, finite (an ok ping)."""

    @property
    def roll_deg(self) -> float:
        """The roll its beam pattern takes, deg (0: level)."""

    @property
    def slant_resolution(self) -> float | None:
        """m per sample, as the pipeline decided (never None for an ok ping)."""


P = TypeVar("P", bound=ChunkPing)


@dataclass(frozen=True)
class PingChunk(Generic[P]):
    """Consecutive pings of one width, sample type and slant resolution, stacked."""

    pings: list[P]
    rows: np.ndarray
    """``(N, 2n)`` display rows, the pings' sample type."""
    altitudes: np.ndarray
    """``(N,)`` float64, m."""
    rolls: np.ndarray | None
    """``(N,)`` float64 deg, or None when every ping is level (the level transform)."""
    slant_resolution: float
    grid: GroundGrid
    """The run's ground grid (fixed by the first chunk)."""


class Chunker(Generic[P]):
    """Gathers ok pings into chunks (module docstring) for one run's ``pipeline``.

    ``refused(pings, error)`` is called for a chunk refused as ``oversized_grid``.
    """

    def __init__(self, pipeline: PingPipeline, refused: Callable[[int, GridError], None],
                 size: int = CHUNK) -> None:
        if size < 1:
            raise ValueError(f"a chunk holds at least 1 ping, got {size}")
        self.pipeline, self.size = pipeline, size
        self._refused = refused
        self._pending: list[P] = []
        self._key: tuple[int, np.dtype, float | None] | None = None

    def add(self, ping: P) -> Iterator[PingChunk[P]]:
        """Add one ok ping; yields the chunks it completes (the pending pings when this one
        differs from them, then these pings once there are ``size``). Exhaust it."""
        key = (ping.row.shape[0], ping.row.dtype, ping.slant_resolution)
        if key != self._key and self._pending:
            yield from self.flush()
        self._key = key
        self._pending.append(ping)
        if len(self._pending) >= self.size:
            yield from self.flush()

    def flush(self) -> Iterator[PingChunk[P]]:
        """The pending pings as a chunk (none when there are none or they are refused)."""
        pending, self._pending = self._pending, []
        if pending:
            chunk = self.close(pending)
            if chunk is not None:
                yield chunk

    def close(self, pings: Sequence[P]) -> PingChunk[P] | None:
        """``pings`` (one width, sample type and slant resolution) stacked as a chunk on the
        run's grid, or None when they would fix an oversized grid (``refused`` is told)."""
        dr = pings[0].slant_resolution
        assert dr is not None  # set for every ok ping
        try:
            grid = self.pipeline.transforms.grid_for(pings[0].row.shape[0] // 2, dr)
        except GridError as e:
            self._refused(len(pings), e)
            return None
        n = len(pings)
        rows = np.stack([p.row for p in pings])
        altitudes = np.fromiter((p.altitude for p in pings), dtype=np.float64, count=n)
        roll = np.fromiter((p.roll_deg for p in pings), dtype=np.float64, count=n)
        return PingChunk(list(pings), rows, altitudes, roll if roll.any() else None, float(dr),
                         grid)

    def canonicalize(self, chunk: PingChunk[P]) -> np.ndarray:
        """The chunk's ``(N, 2m)`` float32 canonical rows, here (docs/spec.md sections 1, 2)."""
        return self.pipeline.canonicalize(chunk.rows, chunk.altitudes, chunk.slant_resolution,
                                          chunk.rolls)
