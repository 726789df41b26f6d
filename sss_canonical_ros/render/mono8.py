"""Pictures of sidescan data: robust display scaling to mono8, and PNG files that never clobber.

Display scaling maps the ``low``-th..``high``-th percentile of the finite values to 0..255
(2nd..98th by default, so a few saturated targets or a dark nadir do not wash out the picture);
NaN (no data) is drawn as 0. Used by the node's waterfall, the replayer's ``--png`` and figures.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from sss_canonical_ros.files import PNG, PNG_SOFTWARE, check_output, write_whole

__all__ = ["display_limits", "to_mono8", "write_png", "write_png_rows"]


def display_limits(values: np.ndarray, low: float = 2.0, high: float = 98.0) -> tuple[float, float]:
    """The ``low``/``high`` percentiles of the finite values, or (0, 1) when there are none."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(finite, [low, high])
    if not hi > lo:
        hi = lo + 1.0
    return float(lo), float(hi)


def to_mono8(
    values: np.ndarray,
    low: float = 2.0,
    high: float = 98.0,
    limits: tuple[float, float] | None = None,
    sample: tuple[int, int] | None = None,
    out: np.ndarray | None = None,
    scratch: np.ndarray | None = None,
) -> np.ndarray:
    """Any-shape array -> uint8 of the same shape, percentile-scaled, NaN as 0.

    ``limits`` fixes the values mapped to 0 and 255 (else the ``low``/``high`` percentiles);
    ``sample`` ``(rows, cols)`` takes those percentiles from a regular sub-sample of at most that
    many rows and columns of a 2-D array (neighbouring pixels carry the same levels, and a
    500 x 5000 window costs ~100 ms in full). Computed in float32, in place: ``out`` (uint8) and
    ``scratch`` (float32) of the array's shape may be given so that nothing is allocated.
    """
    values = np.asarray(values)
    if limits is None:
        view = values
        if sample is not None and values.ndim == 2:
            rows, cols = values.shape
            view = values[:: max(1, -(-rows // sample[0])), :: max(1, -(-cols // sample[1]))]
        limits = display_limits(view, low, high)
    lo, hi = limits
    scratch = np.empty(values.shape, np.float32) if scratch is None else scratch
    out = np.empty(values.shape, np.uint8) if out is None else out
    with np.errstate(invalid="ignore", over="ignore"):
        np.subtract(values, np.float32(lo), out=scratch)
        np.multiply(scratch, np.float32(255.0 / (hi - lo)), out=scratch)
    np.clip(scratch, 0.0, 255.0, out=scratch)
    np.copyto(scratch, 0.0, where=np.isnan(scratch))
    out[...] = scratch  # truncates towards 0
    return out


def write_png(path: str | Path, image: np.ndarray, overwrite: bool = False) -> Path:
    """Write a ``(rows, cols)`` uint8 or ``(rows, cols, 3)`` uint8 picture; refuse to overwrite.

    The file is written whole or not at all (sss_canonical_ros.files ``write_whole``) and
    carries the package's ``Software`` text chunk, by which ``--overwrite`` knows it as the
    package's own (and replaces no other file).
    """
    from PIL import Image  # Pillow is needed only for pictures
    from PIL.PngImagePlugin import PngInfo

    path = Path(path)
    check_output(path, overwrite, PNG)
    image = np.ascontiguousarray(image, dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    info = PngInfo()
    info.add_text("Software", PNG_SOFTWARE)
    write_whole(path, lambda f: Image.fromarray(image).save(f, format="PNG", pnginfo=info),
                PNG, overwrite)
    return path


def _chunk(f: BinaryIO, kind: bytes, data: bytes) -> None:
    f.write(struct.pack(">I", len(data)))
    f.write(kind)
    f.write(data)
    f.write(struct.pack(">I", zlib.crc32(data, zlib.crc32(kind))))


def write_png_rows(path: str | Path, blocks: Iterable[np.ndarray], height: int, width: int,
                   overwrite: bool = False, level: int = 6) -> Path:
    """A ``height`` x ``width`` mono8 PNG from its rows given as uint8 blocks, top first,
    encoded as they come (one block in memory, not the picture); refuses to overwrite.

    Rows are stored unfiltered (PNG filter type 0) and deflated with zlib's run-length strategy:
    on speckled sonar pictures (NaN drawn as runs of 0) that is within a few percent of the size
    Pillow's adaptive filtering gives, at a fifth of the time. Like :func:`write_png` it is
    written whole or not at all and carries the package's ``Software`` text chunk.
    """
    path = Path(path)
    check_output(path, overwrite, PNG)
    if height < 1 or width < 1:
        raise ValueError(f"a PNG has at least one row and column, got {height} x {width}")
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(f: BinaryIO) -> None:
        f.write(b"\x89PNG\r\n\x1a\n")
        _chunk(f, b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
        _chunk(f, b"tEXt", b"Software\x00" + PNG_SOFTWARE.encode())
        deflate = zlib.compressobj(level, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
        rows = 0
        for block in blocks:
            if block.ndim != 2 or block.shape[1] != width:
                raise ValueError(f"block of shape {block.shape} in a PNG {width} wide")
            lines = np.zeros((block.shape[0], width + 1), np.uint8)  # column 0: filter type
            lines[:, 1:] = block
            rows += block.shape[0]
            data = deflate.compress(lines.data.cast("B"))
            if data:
                _chunk(f, b"IDAT", data)
        if rows != height:
            raise ValueError(f"{rows} rows given for a PNG {height} high")
        _chunk(f, b"IDAT", deflate.flush())
        _chunk(f, b"IEND", b"")

    write_whole(path, write, PNG, overwrite)
    return path
