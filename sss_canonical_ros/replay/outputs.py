"""The outputs of a replay besides the bag: spooled rows, the PNG pictures, the NPZ array,
and the check of every output path before anything is written."""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import BinaryIO, Protocol

import numpy as np

from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.errors import SssCanonicalError, os_error_line
from sss_canonical_ros.files import (
    PNG,
    FileFormat,
    FileKind,
    check_output,
    check_writable_folder,
    write_whole,
)
from sss_canonical_ros.io.bags import BAG_FOLDER
from sss_canonical_ros.render.mono8 import display_limits, to_mono8, write_png_rows
from sss_canonical_ros.render.plots import canonical_panel, raw_panel, save_figure, waterfall_figure
from sss_canonical_ros.replay.summary import ReplaySummary

__all__ = [
    "REPLAY_NPZ",
    "Columns",
    "RowSpool",
    "SpooledRows",
    "check_paths",
    "waterfall_blocks",
    "waterfall_picture",
    "write_figure",
    "write_files",
]

#: ``replay --npz``, as ``--overwrite`` knows one this package wrote (every one holds these).
REPLAY_NPZ = FileFormat(FileKind.NPZ, ("canonical", "params"), "NPZ")


class RowSpool:
    """Rows of one width and type appended to an anonymous temporary file; read back mapped,
    or streamed out as they were written (:meth:`copy_to`)."""

    def __init__(self, directory: Path, width: int, dtype: np.dtype) -> None:
        self.width, self.dtype, self.count = width, np.dtype(dtype), 0
        self.failed: str | None = None  # why appending failed (a full disk): outputs skipped
        self._directory = directory
        self._file = tempfile.TemporaryFile(dir=directory, prefix=".sss-replay-")

    def append(self, rows: np.ndarray) -> None:
        if self.failed:
            return
        try:
            # The array's own buffer: no bytes copy of every chunk.
            self._file.write(np.ascontiguousarray(rows, dtype=self.dtype).data.cast("B"))
        except OSError as e:
            self.failed = os_error_line(e)
            raise SssCanonicalError(f"cannot spool rows in {self._directory}: "
                                    f"{self.failed}") from None
        self.count += rows.shape[0]

    def array(self) -> np.ndarray:
        """``(count, width)``, memory-mapped (read-only)."""
        self._file.flush()
        if self.count == 0:
            return np.zeros((0, self.width), dtype=self.dtype)
        return np.memmap(self._file, dtype=self.dtype, mode="r", shape=(self.count, self.width))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.count, self.width)

    def __getitem__(self, index: slice) -> np.ndarray:
        """Rows ``index`` (a slice) read from the file into a new array (nothing mapped:
        the resident memory stays one block, whatever the survey's length)."""
        lo, hi, step = index.indices(self.count)
        n = len(range(lo, hi, step))
        out = np.empty((n, self.width), self.dtype)
        self._file.flush()
        size = self.width * self.dtype.itemsize
        fd = self._file.fileno()
        if step == 1:
            _read_exactly(fd, out.data.cast("B"), lo * size)
        else:
            for k, row in enumerate(range(lo, hi, step)):
                _read_exactly(fd, out[k].data.cast("B"), row * size)
        return out

    def copy_to(self, out: BinaryIO, chunk: int = 8 << 20) -> None:
        """The bytes of the ``count`` rows, in order, to ``out`` (C order: an .npy body)."""
        self._file.flush()
        fd = self._file.fileno()
        left = self.count * self.width * self.dtype.itemsize
        offset = 0
        buf = memoryview(bytearray(min(chunk, max(left, 1))))
        while left:
            part = buf[: min(left, len(buf))]
            _read_exactly(fd, part, offset)
            out.write(part)
            offset += len(part)
            left -= len(part)

    def close(self) -> None:
        self._file.close()


def _read_exactly(fd: int, into: memoryview, offset: int) -> None:
    while len(into):
        got = os.preadv(fd, [into], offset)
        if got <= 0:
            raise OSError(f"spool file ended {len(into)} bytes short")
        into, offset = into[got:], offset + got


class Columns:
    """Per-row values (stamps, altitudes, poses) gathered as one array per chunk, joined
    when read: ``columns[name]`` is the whole column."""

    def __init__(self, dtypes: Mapping[str, type | np.dtype]) -> None:
        self._dtypes = {k: np.dtype(v) for k, v in dtypes.items()}
        self._parts: dict[str, list[np.ndarray]] = {k: [] for k in self._dtypes}

    def append(self, **values: np.ndarray) -> None:
        for k, v in values.items():
            self._parts[k].append(np.asarray(v, dtype=self._dtypes[k]))

    def __getitem__(self, name: str) -> np.ndarray:
        parts = self._parts[name]
        if len(parts) != 1:
            dtype = self._dtypes[name]
            parts[:] = [np.concatenate(parts) if parts else np.zeros(0, dtype)]
        return parts[0]


class SpooledRows(Protocol):
    """What the files of a replay are made of: the rows the bag holds, spooled, with their
    per-row values and the run's grid and CRS (``replay.writer.ChunkWriter`` gathers them)."""

    canonical: RowSpool | None
    raw: RowSpool | None
    meta: Columns
    crs: str

    @property
    def grid(self) -> GroundGrid | None:
        """The run's ground grid, None when no ping fixed it."""

    @property
    def pose_frame_id(self) -> str:
        """The TF frame the rows' poses are in (core.frames: never a CRS string)."""


def waterfall_blocks(rows: np.ndarray | RowSpool, width: int | None = None,
                     block: int = 1024) -> Iterator[np.ndarray]:
    """The uint8 picture of ``(N, w)`` rows (oldest first) as blocks of picture rows, top
    (newest ping) first: scaled like the waterfall (limits from a regular sub-sample of 512
    rows), columns shrunk (box filter) to at most ``width`` if given, one row per ping. Only
    one block is in memory at a time."""
    n = rows.shape[0]
    step = max(1, math.ceil(n / 512))
    limits = display_limits(np.asarray(rows[::step], dtype=np.float64))
    scratch = np.empty((min(block, n), rows.shape[1]), np.float32)
    pixels = np.empty(scratch.shape, np.uint8)
    for hi in range(n, 0, -block):
        lo = max(0, hi - block)
        k = hi - lo
        out = to_mono8(rows[lo:hi], limits=limits, out=pixels[:k], scratch=scratch[:k])[::-1]
        if width is not None and out.shape[1] > width:
            from PIL import Image

            # Columns only (the height is kept): block by block equals the whole picture.
            out = np.asarray(Image.fromarray(np.ascontiguousarray(out)).resize(
                (width, k), Image.Resampling.BOX))
        yield out


def waterfall_picture(rows: np.ndarray, width: int | None = None, block: int = 1024) -> np.ndarray:
    """``(N, w)`` rows oldest first -> uint8 picture newest first, scaled like the waterfall,
    its columns shrunk (box filter) to at most ``width`` if given, one row per ping."""
    parts = list(waterfall_blocks(rows, width, block))
    if not parts:
        return np.zeros((0, rows.shape[1]), np.uint8)
    return np.concatenate(parts)


def check_paths(source: Path, output: Path, files: Sequence[Path | None], overwrite: bool) -> None:
    """Every output checked before anything is read or written: none is the input, none may
    clobber what the user has (io/bags.py, sss_canonical_ros.files say what ``--overwrite``
    may replace), and each folder they go to takes a new file."""
    if not source.exists():
        raise SssCanonicalError(f"{source} does not exist")
    src = source.resolve()
    targets = [output, *[f for f in files if f is not None]]
    for target in targets:
        t = target.resolve()
        if t == src or src in t.parents or t in src.parents:
            raise SssCanonicalError(f"{target} would overwrite the input {source}; choose another")
    resolved = [t.resolve() for t in targets]
    if len(set(resolved)) != len(resolved):
        raise SssCanonicalError("the output bag, --png, --png-raw, --npz and --figure must differ")
    check_output(output, overwrite, BAG_FOLDER)
    check_writable_folder(output.resolve().parent, f"the output bag {output.name}")
    for f in files:
        if f is None:
            continue
        check_output(f, overwrite, REPLAY_NPZ if f.suffix.lower() == ".npz" else PNG)
        check_writable_folder(f.resolve().parent, f.name)


def _npy_entry(zf: zipfile.ZipFile, name: str, array: np.ndarray) -> None:
    with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
        np.lib.format.write_array(f, np.asanyarray(array), allow_pickle=False)


def write_npz(path: Path, pipe: SpooledRows, values: Mapping, overwrite: bool) -> None:
    """The replay's NPZ, as ``np.savez`` writes it (stored, not compressed), the canonical rows
    copied from their spool file in large chunks: no array of them is ever made."""
    grid = pipe.grid
    m = grid.n_bins if grid is not None else 0
    spool = pipe.canonical
    meta = pipe.meta
    arrays: dict[str, np.ndarray] = {
        "stamps_ns": meta["stamps_ns"],
        "log_times_ns": meta["log_times_ns"],
        "altitudes": meta["altitudes"],
        "slant_resolution": meta["slant_resolution"],
        "ground_edges": grid.edges if grid is not None else np.zeros(0),
        "ground_centres": grid.centres if grid is not None else np.zeros(0),
        "display_offsets": grid.display_offsets if grid is not None else np.zeros(0),
        "params": np.array(json.dumps(dict(values), sort_keys=True)),
        # The pose of every row (docs/spec.md section 6.1), NaN where a ping has none.
        "position": meta["position"].reshape(-1, 2),
        "crs": np.array(pipe.crs),
        "pose_frame_id": np.array(pipe.pose_frame_id if pipe.crs else ""),
        "heading_deg": meta["heading_deg"],
        "roll_deg": meta["roll_deg"],
        "pitch_deg": meta["pitch_deg"],
    }

    def write(f: BinaryIO) -> None:
        with zipfile.ZipFile(f, mode="w", compression=zipfile.ZIP_STORED,
                             allowZip64=True) as zf:
            if spool is None:
                _npy_entry(zf, "canonical", np.zeros((0, 2 * m), np.float32))
            else:
                header = {"descr": np.lib.format.dtype_to_descr(spool.dtype),
                          "fortran_order": False, "shape": (spool.count, spool.width)}
                with zf.open("canonical.npy", "w", force_zip64=True) as entry:
                    np.lib.format.write_array_header_1_0(entry, header)
                    spool.copy_to(entry)  # type: ignore[arg-type]
            for name, array in arrays.items():
                _npy_entry(zf, name, array)

    # Whole or not at all: a full disk leaves no 0-byte or half NPZ.
    write_whole(path, write, REPLAY_NPZ, overwrite)


def write_files(pipe: SpooledRows, summary: ReplaySummary, values: Mapping, png: Path | None,
                 png_raw: Path | None, npz: Path | None, png_width: int | None,
                 overwrite: bool, figure: Path | None = None) -> None:
    """The PNG, NPZ and figure outputs, from the spooled rows of the pings written."""
    for path, spool, what in ((png, pipe.canonical, "canonical"), (png_raw, pipe.raw, "raw")):
        if path is None:
            continue
        if spool is not None and spool.failed:
            summary.notes.append(f"{path} not written: its rows could not be spooled "
                                 f"({spool.failed})")
            continue
        rows = spool
        if rows is None or rows.shape[0] == 0:
            summary.notes.append(f"no {what} ping: {path} not written")
            continue
        # Encoded as it is drawn, block by block: no whole picture in memory.
        width = rows.shape[1] if png_width is None else min(png_width, rows.shape[1])
        write_png_rows(path, waterfall_blocks(rows, png_width), rows.shape[0], width,
                       overwrite=overwrite)
        summary.files.append(f"{path} ({rows.shape[0]} x {width})")
    if npz is not None and pipe.canonical is not None and pipe.canonical.failed:
        summary.notes.append(f"{npz} not written: its rows could not be spooled "
                             f"({pipe.canonical.failed})")
    elif npz is not None:
        write_npz(npz, pipe, values, overwrite)
        summary.files.append(f"{npz} ({summary.pings_written} canonical rows)")
    if figure is not None:
        write_figure(figure, pipe, summary, values, overwrite)


def write_figure(path: Path, pipe: SpooledRows, summary: ReplaySummary, values: Mapping,
                 overwrite: bool) -> None:
    """Raw (by slant range) and canonical (by ground range) waterfalls side by side."""
    canonical = pipe.canonical.array() if pipe.canonical is not None else None
    raw = pipe.raw.array() if pipe.raw is not None else None
    grid = pipe.grid
    if canonical is None or raw is None or canonical.shape[0] == 0 or grid is None:
        summary.notes.append(f"no canonical ping: {path} not written")
        return
    resolutions = sorted(set(pipe.meta["slant_resolution"]))
    if len(resolutions) > 1:
        summary.notes.append(f"{path}: the raw panel's slant-range axis is the first ping's "
                             f"({resolutions[0]:g} m per sample of {len(resolutions)})")
    law = values.get("lambertian_law", "")
    figure = waterfall_figure(
        [raw_panel("raw (slant range)", raw, float(pipe.meta["slant_resolution"][0]),
                   float(values.get("first_sample_range", 0.0))),
         canonical_panel(f"canonical, {law} (ground range)", canonical, grid.resolution)],
        title=Path(summary.source.split(":")[0]).name or None)
    save_figure(figure, path, overwrite=overwrite)
    summary.files.append(f"{path} (figure of {canonical.shape[0]} pings)")
