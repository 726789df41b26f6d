"""Co-registered patch pairs where two survey lines see the same seafloor, from their poses.

**Lines.** Each input is one line: its canonical image (pings x bins, display order), its raw
image, and per ping the pose, altitude and ground grid (``io.canonical``, the replayer's rows).
The images are held in memory (one line at a time is what a loop-closure front end compares).

**Where lines overlap.** Each line's footprint is rasterised on a coarse world lattice (cells of
``size / 2``) from the world positions of its bins (docs/spec.md section 6.1), off the nadir
zone. Cells seen by two lines are candidate places; patch centres are taken greedily, at least
``size`` apart, so the pairs do not overlap each other.

**A pair.** Around a centre, each line's patch is a window of its canonical image ``size`` m
along track (pings) by ``size`` m across (bins), on the side that sees the centre, never across
the nadir; both patches get the pixel shape of the first line's. Keypoints are a grid of world
points over the middle of the patch (flat floor), mapped into each line: the ping whose track is
nearest, plus the along-track remainder over the ping spacing; the bin from the offset across
that ping's track (fractional, by the display offsets). ``transform1``/``transform2`` are the
least-squares affine maps of patch pixel ``(column, row)`` to world ``(x, y)`` over the patch,
``line1``/``line2`` the input names. ``--raw`` writes the raw slant-range patches of the same
pings, with the keypoints' raw columns from ``core.mapping`` at each keypoint's ping altitude,
under the same file names, so ``evaluate DIR --baseline DIR_RAW`` compares them pair by pair.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.mapping import PingMapping
from sss_canonical_ros.evaluation.pairs import PatchPair, save_pair
from sss_canonical_ros.io.canonical import CanonicalChunk, canonical_chunks
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.mosaic.grid import MosaicError

__all__ = ["PairLine", "cut_pairs", "find_centres", "line_from_chunks", "survey_pairs",
           "write_pairs"]

#: Keypoints per pair: a ``KEYPOINT_GRID`` x ``KEYPOINT_GRID`` grid over the patch's middle.
KEYPOINT_GRID = 5


@dataclass
class PairLine:
    """One survey line in memory: images, poses, altitudes and its grid's display offsets."""

    name: str
    canonical: np.ndarray
    raw: np.ndarray | None
    x: np.ndarray
    y: np.ndarray
    heading_deg: np.ndarray
    altitudes: np.ndarray
    offsets: np.ndarray
    mapping: PingMapping
    nadir: float
    """Smallest |offset| with data (m): the nadir zone's edge."""
    slant_resolution: float
    """m per raw sample."""

    @property
    def spacing(self) -> float:
        """Median distance between consecutive pings with a pose, m."""
        d = np.hypot(np.diff(self.x), np.diff(self.y))
        d = d[np.isfinite(d) & (d > 0)]
        return float(np.median(d)) if d.size else math.nan

    def locate(self, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional ``(row, column)`` of world points in the canonical image (NaN: unseen).

        The row is the ping whose beam plane (across its heading) passes nearest the point,
        plus the remainder along its heading over the ping spacing; where the track comes back
        (a turn), the pass nearest the point across track wins.
        """
        e, n = np.atleast_1d(e).astype(np.float64), np.atleast_1d(n).astype(np.float64)
        idx = np.flatnonzero(np.isfinite(self.x) & np.isfinite(self.y)
                             & np.isfinite(self.heading_deg))
        rows = np.full(e.shape, np.nan)
        cols = np.full(e.shape, np.nan)
        if idx.size < 2:
            return rows, cols
        psi = np.radians(self.heading_deg[idx])
        sin, cos = np.sin(psi), np.cos(psi)
        reach = float(np.max(np.abs(self.offsets)))
        spacing = self.spacing
        for k in range(e.size):
            de, dn = e[k] - self.x[idx], n[k] - self.y[idx]
            along = de * sin + dn * cos
            across = de * cos - dn * sin
            near = (np.abs(along) <= spacing) & (np.abs(across) <= reach)
            if not near.any():
                continue
            cand = np.flatnonzero(near)
            j = cand[np.argmin(np.abs(across[cand]) + np.abs(along[cand]))]
            if abs(across[j]) < self.nadir:
                continue
            rows[k] = idx[j] + along[j] / spacing
            cols[k] = float(np.interp(across[j], self.offsets, np.arange(self.offsets.size)))
        return rows, cols

    def world(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World ``(x, y)`` of fractional image positions (the inverse of :meth:`locate`)."""
        rows, cols = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)
        i = np.clip(np.rint(rows).astype(np.intp), 0, self.x.size - 1)
        psi = np.radians(self.heading_deg[i])
        along = (rows - i) * self.spacing
        o = np.interp(cols, np.arange(self.offsets.size), self.offsets)
        e = self.x[i] + along * np.sin(psi) + o * np.cos(psi)
        n = self.y[i] + along * np.cos(psi) - o * np.sin(psi)
        return e, n


def line_from_chunks(name: str, chunks: Iterable[CanonicalChunk], keep_raw: bool) -> PairLine:
    """Gather one input's chunks into a :class:`PairLine` (MosaicError: no pose)."""
    canon, raw, x, y, h, alts = [], [], [], [], [], []
    first: CanonicalChunk | None = None
    for b in chunks:
        if first is None:
            first = b
        elif b.canonical.shape[1] != first.canonical.shape[1]:
            continue  # another grid: pairs need one image per line
        canon.append(b.canonical)
        if keep_raw and b.raw.shape[1] == first.raw.shape[1]:
            raw.append(b.raw.astype(np.float32))
        bx, by, bh = b.positions
        x.append(bx)
        y.append(by)
        h.append(bh)
        alts.append(np.array([p.altitude for p in b.pings]))
    if first is None:
        raise MosaicError(f"{name}: no canonical ping")
    xs = np.concatenate(x)
    if not np.isfinite(xs).any():
        raise MosaicError(f"{name}: no ping has a pose")
    mapping = PingMapping(first.config, first.raw.shape[1] // 2, first.grid)
    offsets = first.grid.display_offsets
    image = np.concatenate(canon)
    has = np.isfinite(image).any(axis=0)
    nadir = float(np.min(np.abs(offsets[has]))) if has.any() else 0.0
    raws = np.concatenate(raw) if keep_raw and raw else None
    return PairLine(name, image, raws, xs, np.concatenate(y), np.concatenate(h),
                    np.concatenate(alts), offsets, mapping, nadir, first.slant_resolution)


def _footprint(line: PairLine, cell: float) -> set[tuple[int, int]]:
    """Coarse world cells the line's bins (off the nadir) fall in."""
    step = max(1, int(cell / max(line.spacing, 1e-6) / 2))
    cols = np.flatnonzero(np.abs(line.offsets) > line.nadir + cell)
    cols = cols[:: max(1, cols.size // 64)]
    rows = np.arange(0, line.x.size, step)
    rows = rows[np.isfinite(line.x[rows])]
    e, n = line.world(np.repeat(rows, cols.size), np.tile(cols, rows.size))
    i, j = np.floor(n / cell).astype(np.int64), np.floor(e / cell).astype(np.int64)
    return set(zip(i.tolist(), j.tolist(), strict=True))


def find_centres(a: PairLine, b: PairLine, size: float) -> list[tuple[float, float]]:
    """World points both lines see, at least ``size`` m apart (greedy, in cell order)."""
    cell = size / 2.0
    common = sorted(_footprint(a, cell) & _footprint(b, cell))
    chosen: list[tuple[float, float]] = []
    for i, j in common:
        c = ((j + 0.5) * cell, (i + 0.5) * cell)
        if all(math.hypot(c[0] - q[0], c[1] - q[1]) >= size for q in chosen):
            chosen.append(c)
    return chosen


def _window(line: PairLine, row: float, col: float, shape: tuple[int, int]
            ) -> tuple[int, int] | None:
    """Top-left of a ``shape`` window centred on ``(row, col)``, on one side, inside."""
    h, w = shape
    r0, c0 = int(round(row - (h - 1) / 2)), int(round(col - (w - 1) / 2))
    m = line.offsets.size // 2
    if r0 < 0 or r0 + h > line.canonical.shape[0]:
        return None
    if not ((c0 >= m or c0 + w <= m) and c0 >= 0 and c0 + w <= 2 * m):
        return None  # across the nadir or beyond the swath
    return r0, c0


def _affine(line: PairLine, r0: int, c0: int, shape: tuple[int, int]) -> np.ndarray:
    """Least-squares ``(2, 3)`` map of patch pixel (column, row) to world (x, y)."""
    h, w = shape
    rr, cc = np.meshgrid(np.linspace(0, h - 1, 5), np.linspace(0, w - 1, 5), indexing="ij")
    e, n = line.world(rr.ravel() + r0, cc.ravel() + c0)
    a = np.column_stack([cc.ravel(), rr.ravel(), np.ones(rr.size)])
    coef, *_ = np.linalg.lstsq(a, np.column_stack([e, n]), rcond=None)
    return coef.T


def _raw_patch(line: PairLine, r0: int, rows: np.ndarray, cols: np.ndarray, centre_col: float,
               shape: tuple[int, int], width: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The raw patch of the same pings, and the keypoints' raw (row, column)."""
    assert line.raw is not None
    h = shape[0]
    mid = int(np.clip(round(r0 + (h - 1) / 2), 0, line.x.size - 1))
    centre = float(line.mapping.canonical_to_raw(centre_col, line.altitudes[mid]).column)
    kp_cols = np.array([float(line.mapping.canonical_to_raw(c, line.altitudes[int(round(r))])
                              .column) for r, c in zip(rows, cols, strict=True)])
    if not (math.isfinite(centre) and np.all(np.isfinite(kp_cols))):
        return None
    c0 = int(round(centre - (width - 1) / 2))
    n = line.raw.shape[1] // 2
    if not ((c0 >= n or c0 + width <= n) and c0 >= 0 and c0 + width <= 2 * n):
        return None
    patch = line.raw[r0 : r0 + h, c0 : c0 + width]
    return patch, np.column_stack([rows - r0, kp_cols - c0])


def cut_pairs(a: PairLine, b: PairLine, size: float, raw: bool = False
              ) -> list[tuple[PatchPair, PatchPair | None]]:
    """Every pair of ``a`` and ``b`` (module docstring): canonical, and raw when asked."""
    dg = float(np.median(np.abs(np.diff(a.offsets))))
    shape = (int(round(size / a.spacing)) | 1, int(round(size / dg)) | 1)
    out = []
    for ce, cn in find_centres(a, b, size):
        located = [ln.locate(np.array([ce]), np.array([cn])) for ln in (a, b)]
        if any(not np.isfinite(r[0]) or not np.isfinite(c[0]) for r, c in located):
            continue
        wins = [_window(ln, float(r[0]), float(c[0]), shape)
                for ln, (r, c) in zip((a, b), located, strict=True)]
        if any(w is None for w in wins):
            continue
        # keypoints: a grid of world points over the middle 60 % of line a's patch
        (ar0, ac0), (br0, bc0) = wins  # type: ignore[misc]
        g = np.linspace(0.2, 0.8, KEYPOINT_GRID)
        gr, gc = np.meshgrid(ar0 + g * (shape[0] - 1), ac0 + g * (shape[1] - 1), indexing="ij")
        we, wn = a.world(gr.ravel(), gc.ravel())
        kps = []
        for ln, (r0, c0) in ((a, (ar0, ac0)), (b, (br0, bc0))):
            r, c = ln.locate(we, wn)
            kps.append(np.column_stack([r - r0, c - c0]))
        inside = np.ones(we.size, bool)
        for kp in kps:
            inside &= (np.all(np.isfinite(kp), axis=1) & (kp[:, 0] >= 0)
                       & (kp[:, 0] <= shape[0] - 1) & (kp[:, 1] >= 0)
                       & (kp[:, 1] <= shape[1] - 1))
        if inside.sum() < 4:
            continue
        patches = [ln.canonical[r0 : r0 + shape[0], c0 : c0 + shape[1]]
                   for ln, (r0, c0) in ((a, (ar0, ac0)), (b, (br0, bc0)))]
        if any(np.isnan(p).mean() > 0.2 for p in patches):
            continue
        pair = PatchPair(patches[0], patches[1], kps[0][inside], kps[1][inside],
                         transform1=_affine(a, ar0, ac0, shape),
                         transform2=_affine(b, br0, bc0, shape), line1=a.name, line2=b.name,
                         representation="canonical")
        raw_pair = None
        if raw and a.raw is not None and b.raw is not None:
            width = int(round(size / a.slant_resolution)) | 1  # size m of slant range
            cut = []
            for ln, (r0, c0), kp in ((a, (ar0, ac0), kps[0]), (b, (br0, bc0), kps[1])):
                cut.append(_raw_patch(ln, r0, kp[inside, 0] + r0, kp[inside, 1] + c0,
                                      c0 + (shape[1] - 1) / 2, shape, width))
            if all(c is not None for c in cut):
                (p1, k1), (p2, k2) = cut  # type: ignore[misc]
                raw_pair = PatchPair(p1, p2, k1, k2, line1=a.name, line2=b.name,
                                     representation="raw")
        out.append((pair, raw_pair))
    return out


def write_pairs(lines: list[PairLine], size: float, out: Path, raw_out: Path | None,
                overwrite: bool = False, progress: Callable[[int], None] | None = None
                ) -> tuple[int, int]:
    """Cut and write the pairs of every two lines; ``(pairs written, raw pairs written)``."""
    written = raw_written = 0
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            for k, (pair, raw_pair) in enumerate(cut_pairs(lines[i], lines[j], size,
                                                           raw_out is not None)):
                if raw_out is not None and raw_pair is None:
                    continue  # both folders hold the same names
                name = f"{lines[i].name}__{lines[j].name}__{k:03d}.npz"
                save_pair(out / name, pair, overwrite)
                written += 1
                if raw_out is not None and raw_pair is not None:
                    save_pair(raw_out / name, raw_pair, overwrite)
                    raw_written += 1
                if progress is not None:
                    progress(1)
    return written, raw_written


def survey_pairs(source: SurveySource, size: float, out: Path, raw_out: Path | None = None,
                 overwrite: bool = False, progress: Callable[[int], None] | None = None
                 ) -> tuple[int, int]:
    """The pairs of every two lines of ``source`` (each input one line, read through the
    replayer's pipeline) into ``out``, and the raw ones into ``raw_out``; ``(pairs written, raw
    pairs written)``; ``progress(1)`` after each ping read. MosaicError with the reason: fewer
    than two lines, a bad size, an output that is no folder, lines that do not overlap."""
    if len(source.paths) < 2:
        raise MosaicError("pairs needs at least two survey lines")
    if not (size > 0):
        raise MosaicError(f"--size must be a positive number of metres, got {size}")
    folders = [f for f in (out, raw_out) if f is not None]
    for folder in folders:
        if folder.exists() and not folder.is_dir():
            raise MosaicError(f"{folder} exists and is not a folder")
    lines = [line_from_chunks(one.path.name, canonical_chunks(one, progress=progress),
                               raw_out is not None) for one in source.each()]
    for folder in folders:
        folder.mkdir(parents=True, exist_ok=True)
    written, raw_written = write_pairs(lines, size, out, raw_out, overwrite)
    if written == 0:
        raise MosaicError("the lines do not overlap: no place is seen by two of them "
                          f"(footprints from the poses, patches of {size:g} m)")
    return written, raw_written
