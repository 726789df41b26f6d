"""The rolling waterfall of canonical pings and its mono8 picture (docs/spec.md section 3).

The waterfall holds the last ``height`` canonical rows, newest in row 0; rows not filled yet are
NaN. Its picture maps the 2nd..98th percentiles of the window's finite values to 0..255 (as
:func:`~sss_canonical_ros.render.mono8.to_mono8` does, so the scaling follows the survey), with NaN
(no data, nadir zone, rows not filled yet) drawn as 0. The percentiles are taken on a
regular sub-sample of at most :data:`SAMPLE_ROWS` x :data:`SAMPLE_COLUMNS` values: a 500 x 5000
window would otherwise cost ~100 ms per picture, and neighbouring bins carry the same levels.

**Memory budget.** A waterfall holds its rows and three working copies (window, scratch, picture):
13 bytes per cell. It never holds more than :data:`MEMORY_BUDGET` bytes: when ``height x width``
cells would exceed it, each row is shrunk on push by an integer factor ``stride`` (the mean of
the finite bins of each block of ``stride`` columns, NaN where a block has none), so the picture
is ``ceil(width / stride)`` columns wide. Ordinary grids (500 x 2 x 3000 bins: 39 MB) are kept
whole; a grid of 2 x 10^6 bins gives a picture ~1/100 of its width instead of 13 GB.

:meth:`Waterfall.push` and :meth:`Waterfall.picture` may run in different threads (the node
renders in its own callback group so that rendering never delays a ping).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.render.mono8 import to_mono8

__all__ = ["MEMORY_BUDGET", "SAMPLE_COLUMNS", "SAMPLE_ROWS", "Snapshot", "Waterfall", "render"]

#: At most this many rows and columns of the window enter the display percentiles.
SAMPLE_ROWS = 64
SAMPLE_COLUMNS = 1024
#: Bytes a waterfall may hold (its rows and working copies), whatever its height and width.
MEMORY_BUDGET = 256 * 1024 * 1024
_BYTES_PER_CELL = 4 + 4 + 4 + 1  # rows, window and scratch float32, picture uint8


def render(
    window: np.ndarray,
    low: float = 2.0,
    high: float = 98.0,
    out: np.ndarray | None = None,
    scratch: np.ndarray | None = None,
) -> np.ndarray:
    """``(rows, cols)`` float window -> uint8 picture, scaled by its robust percentiles.

    :func:`~sss_canonical_ros.render.mono8.to_mono8` with the percentiles from a sub-sample of at
    most :data:`SAMPLE_ROWS` x :data:`SAMPLE_COLUMNS` values (~3 ms for 500 x 5000), which
    matters beside a ping stream; ``out`` and ``scratch`` avoid allocating.
    """
    return to_mono8(window, low, high, sample=(SAMPLE_ROWS, SAMPLE_COLUMNS), out=out,
                    scratch=scratch)


@dataclass(frozen=True)
class Snapshot:
    """The waterfall at one moment: ``rows`` newest first, ``version`` (rows pushed so far)
    and ``tag``, what came with the newest row (the node passes its ping's header)."""

    version: int
    tag: object
    rows: np.ndarray


class Waterfall:
    """The last ``height`` canonical rows of width ``width`` (a ring buffer), newest first.

    Rows wider than the :data:`MEMORY_BUDGET` allows at ``height`` are shrunk by ``stride``
    columns on push (see the module docstring); :attr:`columns` is the width kept.
    ``version`` counts the rows pushed since the waterfall started, so a publisher can tell
    whether the picture changed since it last sent one.
    """

    def __init__(self, height: int, width: int) -> None:
        if height < 1 or width < 1:
            raise ValueError(f"a waterfall needs height and width >= 1, got {height} x {width}")
        max_columns = max(1, MEMORY_BUDGET // (_BYTES_PER_CELL * height))
        self._width = width
        self.stride = -(-width // max_columns)  # ceil: columns of a row per column kept
        columns = -(-width // self.stride)
        self._rows = np.full((height, columns), np.nan, dtype=np.float32)
        self._next = 0  # ring slot the next row goes into
        self._version = 0
        self._tag: object = None
        self._lock = threading.Lock()
        # Buffers of picture(), reused: a 500 x 5000 window is 10 MB per copy.
        self._draw_lock = threading.Lock()
        self._window = np.empty_like(self._rows)
        self._scratch = np.empty_like(self._rows)
        self._picture = np.empty(self._rows.shape, np.uint8)

    @property
    def height(self) -> int:
        """Rows kept (and rows of the picture)."""
        return self._rows.shape[0]

    @property
    def width(self) -> int:
        """Width of a canonical row, 2m (what :meth:`push` takes)."""
        return self._width

    @property
    def columns(self) -> int:
        """Columns kept per row (and of the picture): ``ceil(width / stride)``."""
        return self._rows.shape[1]

    @property
    def nbytes(self) -> int:
        """Bytes held by the rows and the working copies (at most :data:`MEMORY_BUDGET`)."""
        return sum(a.nbytes for a in (self._rows, self._window, self._scratch, self._picture))

    @property
    def version(self) -> int:
        """Rows pushed since the waterfall started."""
        return self._version

    def push(self, row: np.ndarray, tag: object = None) -> None:
        """Add the newest canonical row ``(width,)`` and what goes with it (``tag``)."""
        row = np.asarray(row)
        if row.shape != (self.width,):
            raise ValueError(f"waterfall rows are ({self.width},), got shape {row.shape}")
        if self.stride > 1:
            row = _shrink(row, self.stride, self.columns)
        with self._lock:
            self._rows[self._next] = row
            self._next = (self._next + 1) % self.height
            self._version += 1
            self._tag = tag

    def window(self, out: np.ndarray | None = None) -> Snapshot:
        """A copy of the ``(height, width)`` float32 rows (into ``out``), newest first."""
        with self._lock:
            # Slots next-1, next-2, ... 0, height-1, ..., next: newest to oldest.
            order = (self._next - 1 - np.arange(self.height)) % self.height
            rows = np.take(self._rows, order, axis=0, out=out)
            return Snapshot(self._version, self._tag, rows)

    def picture(self) -> Snapshot:
        """The window as :func:`render` draws it: ``rows`` is ``(height, width)`` uint8 (a copy)."""
        with self._draw_lock:
            snap = self.window(out=self._window)
            picture = render(snap.rows, out=self._picture, scratch=self._scratch)
            return Snapshot(snap.version, snap.tag, picture.copy())

    def resized(self, height: int) -> Waterfall:
        """A waterfall of ``height`` rows holding the newest rows of this one."""
        snap = self.window()
        out = Waterfall(height, self.width)
        keep = snap.rows[: min(height, self.height, snap.version)]
        if out.stride != self.stride:
            # A new height can change the stride the memory budget allows. Whole rows are
            # shrunk as push() shrinks them; rows shrunk by another factor cannot be re-shrunk
            # exactly, so the new waterfall starts empty rather than guess.
            keep = (_shrink(keep, out.stride, out.columns) if self.stride == 1
                    else np.empty((0, out.columns), np.float32))
        out._rows[: keep.shape[0]] = keep[::-1]  # oldest first into slots 0..k-1
        out._next = keep.shape[0] % height
        out._version, out._tag = snap.version, snap.tag
        return out


def _shrink(row: np.ndarray, stride: int, columns: int) -> np.ndarray:
    """``(..., width)`` -> ``(..., columns)`` float32: the mean of the finite values of each
    block of ``stride`` columns (NaN where a block has none); the last block may be shorter."""
    padded = np.full((*row.shape[:-1], columns * stride), np.nan, dtype=np.float32)
    padded[..., : row.shape[-1]] = row
    blocks = padded.reshape(*row.shape[:-1], columns, stride)
    finite = np.isfinite(blocks)
    count = finite.sum(axis=-1)
    total = np.where(finite, blocks, 0.0).sum(axis=-1, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan).astype(np.float32)
