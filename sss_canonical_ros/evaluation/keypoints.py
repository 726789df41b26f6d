"""Annotations (ping, column) between raw and canonical columns (``sss-canonical map-keypoints``).

The input CSV has a header row with at least ``ping`` and ``column``: ``ping`` is the 0-based
index of the ping among the survey's pings (every ping message, in order, as the XTF ping
number), ``column`` a display column (fractional allowed, pixel centres at integers) of the
raw ping (``--to canonical``) or of its canonical row (``--to raw``). Each row is mapped with
that ping's altitude (:class:`~sss_canonical_ros.core.PingMapping`), chosen by the
``altitude_source`` parameter (``topic``, ``sonar`` or ``topic_then_sonar``) as the node does.

The output CSV keeps every input column and row in order, replaces ``column`` by the mapped
column and appends ``side`` (port / starboard), ``ground_range_m`` and ``slant_range_m``.
A row that cannot be mapped (nadir zone, water column, beyond the range, a ping without
altitude, or no such ping) gets empty cells there and is counted in the summary.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from sss_canonical_ros.core import PingMapping
from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.files import FileFormat, FileKind, check_output, write_whole
from sss_canonical_ros.io.survey import Survey, SurveySource

__all__ = ["DIRECTIONS", "KEYPOINTS_CSV", "KeypointSummary", "PingGeometry", "map_keypoints",
           "ping_geometry"]

DIRECTIONS = ("canonical", "raw")
#: The columns every output CSV has, by which ``--overwrite`` knows one this package wrote.
KEYPOINTS_CSV = FileFormat(FileKind.CSV, ("ping", "column", "side", "ground_range_m",
                                          "slant_range_m"), "map-keypoints CSV")


@dataclass(frozen=True)
class PingGeometry:
    """Per ping of a survey: altitude (m, NaN without), samples per side, slant resolution."""

    altitude: np.ndarray
    n_samples: np.ndarray
    slant_resolution: np.ndarray


@dataclass(frozen=True)
class KeypointSummary:
    """What ``map-keypoints`` did."""

    rows: int
    mapped: int
    unmapped: int

    def line(self, direction: str, output: Path) -> str:
        """The summary printed by the command."""
        return (f"{self.rows} annotations to {direction} columns into {output}: {self.mapped} "
                f"mapped, {self.unmapped} not (nadir zone, water column, beyond the range, no "
                f"altitude or no such ping)")


def ping_geometry(
    source: SurveySource | str | Path,
    progress: Callable[[int, int | None], None] | None = None,
) -> PingGeometry:
    """One pass over the survey: every ping's altitude and layout, as replay decides them."""
    alts: list[float] = []
    sizes: list[int] = []
    drs: list[float] = []
    with Survey(source, progress=progress) as survey:
        default_dr = survey.pipeline.slant_resolution(None)
        for p in survey:  # every ping's altitude and slant resolution as the pipeline decides
            if p.row.size == 0:  # a message that is no ping still takes its index
                alts.append(math.nan)
                sizes.append(0)
                drs.append(default_dr)
                continue
            alts.append(p.altitude)
            sizes.append(p.row.shape[0] // 2)
            drs.append(p.slant_resolution if p.slant_resolution is not None else default_dr)
    return PingGeometry(np.array(alts, dtype=np.float64), np.array(sizes, dtype=np.intp),
                        np.array(drs, dtype=np.float64))


def map_keypoints(
    source: SurveySource | str | Path,
    input_csv: str | Path,
    output_csv: str | Path,
    to: str,
    overwrite: bool = False,
    progress: Callable[[int, int | None], None] | None = None,
) -> KeypointSummary:
    """Map the annotations of ``input_csv`` to ``to`` (canonical or raw) columns; see module."""
    if to not in DIRECTIONS:
        raise SssCanonicalError(f"--to must be canonical or raw, got {to!r}")
    source = SurveySource.of(source)
    input_csv, output_csv = Path(input_csv), Path(output_csv)
    if output_csv.resolve() == input_csv.resolve():
        raise SssCanonicalError("the output CSV must not be the input CSV")
    check_output(output_csv, overwrite, KEYPOINTS_CSV)  # before the survey is read
    header, records, pings, columns = _read_annotations(input_csv)
    config = config_from_parameters(validate_parameters(dict(source.params)))
    geo = ping_geometry(source, progress)

    n_total = geo.altitude.size
    known = (pings >= 0) & (pings < n_total)
    idx = np.where(known, pings, 0)
    alt = np.where(known, geo.altitude[idx] if n_total else np.nan, np.nan)
    mapped_col = np.full(pings.size, np.nan)
    side = np.zeros(pings.size, dtype=np.int8)
    ground = np.full(pings.size, np.nan)
    slant = np.full(pings.size, np.nan)
    # One mapping per layout (samples, resolution): usually one for the whole survey. The grid
    # is the one the first ping fixes, as in the node and the replayer.
    first = int(np.argmax(geo.n_samples > 0)) if (geo.n_samples > 0).any() else None
    grid = None
    if first is not None:
        grid = PingMapping(config.replace(slant_resolution=float(geo.slant_resolution[first])),
                           int(geo.n_samples[first])).grid
    for n, dr in {(int(geo.n_samples[i]), float(geo.slant_resolution[i]))
                  for i in np.unique(idx[known])}:
        if n == 0:
            continue
        sel = known & (geo.n_samples[idx] == n) & (geo.slant_resolution[idx] == dr)
        mapping = PingMapping(config.replace(slant_resolution=dr), n, grid)
        if to == "canonical":
            pos = mapping.raw_to_canonical(columns[sel], alt[sel])
            mapped_col[sel], ground[sel], side[sel] = pos.column, pos.ground_range, pos.side
            slant[sel] = np.where(np.isfinite(pos.ground_range),
                                  np.hypot(pos.ground_range, alt[sel]), np.nan)
        else:
            raw = mapping.canonical_to_raw(columns[sel], alt[sel])
            mapped_col[sel], slant[sel], side[sel] = raw.column, raw.slant_range, raw.side
            ground[sel] = np.where(np.isfinite(raw.slant_range),
                                   np.sqrt(np.maximum(raw.slant_range**2 - alt[sel]**2, 0.0)),
                                   np.nan)
    _write_annotations(output_csv, header, records, (mapped_col, side, ground, slant),
                       overwrite)
    ok = int(np.isfinite(mapped_col).sum())
    return KeypointSummary(rows=int(pings.size), mapped=ok, unmapped=int(pings.size) - ok)


def _read_annotations(path: Path) -> tuple[list[str], list[list[str]], np.ndarray, np.ndarray]:
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise SssCanonicalError(f"cannot read {path}: {e.strerror}") from e
    if not rows:
        raise SssCanonicalError(f"{path} is empty; it needs a header with ping and column")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("ping", "column") if c not in header]
    if missing:
        raise SssCanonicalError(
            f"{path}: the header has no {' and no '.join(missing)} column (found: "
            f"{', '.join(header) or 'nothing'})"
        )
    ip, ic = header.index("ping"), header.index("column")
    records, pings, cols = [], [], []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) < len(header):
            raise SssCanonicalError(f"{path} line {line}: {len(row)} cells, the header has "
                                    f"{len(header)}")
        try:
            ping = float(row[ip])
            # An empty column is an annotation without a position (as this command writes).
            col = float(row[ic]) if row[ic].strip() else math.nan
        except ValueError:
            raise SssCanonicalError(
                f"{path} line {line}: ping {row[ip]!r} and column {row[ic]!r} must be numbers"
            ) from None
        if not ping.is_integer():
            raise SssCanonicalError(f"{path} line {line}: ping must be an integer, got {row[ip]}")
        records.append(row)
        pings.append(int(ping))
        cols.append(col)
    return header, records, np.array(pings, dtype=np.int64), np.array(cols, dtype=np.float64)


def _write_annotations(path: Path, header: list[str], records: list[list[str]],
                       mapped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                       overwrite: bool) -> None:
    """The records with their mapped ``(column, side, ground, slant)``, written whole."""
    column, side, ground, slant = mapped
    ic = header.index("column")

    def cell(v: float) -> str:
        return f"{v:.4f}" if math.isfinite(v) else ""

    # The appended columns replace same-named input columns (a mapped file mapped back).
    names = list(header)
    slots = []
    for extra in ("side", "ground_range_m", "slant_range_m"):
        if extra not in names:
            names.append(extra)
        slots.append(names.index(extra))

    def write(f: IO[Any]) -> None:
        w = csv.writer(f)
        w.writerow(names)
        for i, row in enumerate(records):
            out = list(row[: len(header)]) + [""] * (len(names) - len(header))
            out[ic] = cell(column[i])
            ok = math.isfinite(column[i])
            values = (("port", "starboard")[side[i]] if ok else "", cell(ground[i]),
                      cell(slant[i]))
            for slot, value in zip(slots, values, strict=True):
                out[slot] = value
            w.writerow(out)

    # Whole or not at all: never a half-written output under the final name.
    write_whole(path, write, KEYPOINTS_CSV, overwrite, text=True)
