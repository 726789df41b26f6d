"""``sss-canonical mosaic INPUT... -o MOSAIC.tif --resolution M [--crs CRS]``: a GeoTIFF mosaic.

Every input (rosbag2 folder, ``.mcap`` or ``.xtf``) is read with ``replay``'s parameters and
through its pipeline (``io.canonical``: the rows ``replay`` writes), and each canonical row is
placed by its ping's pose (docs/spec.md section 6.1) into one raster (``mosaic.accumulate``:
weighted mean, weight falling with the distance from the track, or ``--blend nearest``),
written window by window as a tiled, compressed GeoTIFF with overviews (``mosaic.writer``).

**CRS.** The CRS is the inputs' (an XTF's UTM zone, a bag's pose frame id). Inputs in different
CRSs are refused with the reason unless ``--crs`` names the one to use: then every position is
reprojected with pyproj and every heading turned to the target grid's north. A bag frame id
that is no CRS (``map``, ``odom``) is used as it is and the GeoTIFF carries no CRS.

**Bad input**, one line and exit 1: an input without a pose source or with no ping having a
pose, mixed CRSs, a CRS pyproj does not know, an output that exists (without ``--overwrite``)
or whose folder does not exist or is not writable. A corrupt or truncated input stops the
reading there: the mosaic of everything read before the fault is written (a valid GeoTIFF),
then the fault is reported in one line (exit 1); later inputs are not read.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sss_canonical_ros.commands.options import add_survey_options
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.canonical import StreamCounts, canonical_chunks
from sss_canonical_ros.io.parameter_file import resolve_parameters
from sss_canonical_ros.mosaic.accumulate import DEFAULT_MAX_GAP, Blend, MosaicAccumulator
from sss_canonical_ros.mosaic.grid import MosaicError
from sss_canonical_ros.mosaic.writer import parse_crs, write_accumulated

__all__ = ["MosaicSummary", "Reprojection", "add_arguments", "check_output", "make_mosaic",
           "run", "survey_crs"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical mosaic``."""
    parser.description = (
        "Place the canonical rows of one or more surveys (rosbag2 folders, .mcap, .xtf) by "
        "their poses into one georeferenced GeoTIFF (float32, NaN nodata, tiled, DEFLATE, "
        "overviews), in bounded memory."
    )
    parser.add_argument("inputs", metavar="INPUT", type=Path, nargs="+",
                        help="rosbag2 folder, .mcap or .xtf file with poses (read only)")
    parser.add_argument("-o", "--output", metavar="MOSAIC.tif", type=Path, required=True,
                        help="the GeoTIFF to write (refused if it exists)")
    parser.add_argument("--resolution", metavar="M", type=float, required=True,
                        help="pixel size, m")
    parser.add_argument("--crs", metavar="CRS",
                        help="the CRS to mosaic in (e.g. EPSG:32633); needed when the inputs' "
                             "CRSs differ")
    add_survey_options(parser)
    parser.add_argument("--blend", choices=[b.value for b in Blend], default=Blend.WEIGHTED.value,
                        help="weighted: mean weighted by s/(s+|offset|) (default); nearest: "
                             "the bin nearest its track")
    parser.add_argument("--weight-scale", metavar="M", type=float,
                        help="s of the weight, m (default: a quarter of the swath half-width)")
    parser.add_argument("--max-gap", metavar="M", type=float, default=DEFAULT_MAX_GAP,
                        help=f"pings farther apart are not joined (default {DEFAULT_MAX_GAP:g})")
    parser.add_argument("--max-memory", metavar="MB", type=float, default=256.0,
                        help="memory for raster tiles; the rest is spooled to disk (default 256)")
    parser.add_argument("--png", metavar="FILE", type=Path,
                        help="also draw a preview PNG with a scale bar and a north arrow")
    parser.add_argument("--overwrite", action="store_true", help="replace existing outputs")


def check_output(path: Path, overwrite: bool, what: str = "output") -> None:
    """Refuse an existing ``path`` (without ``overwrite``) or an unwritable folder."""
    if path.exists() and not overwrite:
        raise MosaicError(f"{path} exists; refusing to overwrite it (use --overwrite)")
    if path.exists() and path.is_dir():
        raise MosaicError(f"{what} {path} is a folder")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise MosaicError(f"cannot write {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise MosaicError(f"cannot write {path}: folder {parent} is not writable")


@dataclass
class Reprojection:
    """Positions and headings from one CRS into another (pyproj), or as they are."""

    source: str
    target: str
    _transformer: object = None

    def __post_init__(self) -> None:
        if self.source == self.target:
            return
        from pyproj import CRS, Transformer
        from pyproj.exceptions import CRSError

        try:
            src, dst = CRS.from_user_input(self.source), CRS.from_user_input(self.target)
        except CRSError as e:
            raise MosaicError(f"cannot reproject from {self.source!r} to {self.target!r}: "
                              f"{e}") from e
        self._transformer = Transformer.from_crs(src, dst, always_xy=True)

    def __call__(self, x: np.ndarray, y: np.ndarray, heading_deg: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._transformer is None:
            return x, y, heading_deg
        t = self._transformer
        psi = np.radians(heading_deg)
        x2, y2 = t.transform(x, y)  # type: ignore[attr-defined]
        # the heading in the target grid: where a point 10 m ahead goes
        xa, ya = t.transform(x + 10.0 * np.sin(psi), y + 10.0 * np.cos(psi))  # type: ignore[attr-defined]
        heading = np.degrees(np.arctan2(np.asarray(xa) - x2, np.asarray(ya) - y2)) % 360.0
        return np.asarray(x2), np.asarray(y2), heading


def survey_crs(path: Path, given: dict, args: argparse.Namespace) -> str:
    """The CRS of an input: read until its first ping with a pose (MosaicError: none)."""
    from sss_canonical_ros.io.survey import Survey

    with Survey(path, args.ping_topic, args.altitude_topic, given,
                xtf_pair=args.xtf_pair) as survey:
        if not survey.has_pose_source:
            raise MosaicError(f"{path}: no pose source (set the pose_topic parameter, e.g. "
                              f"-p pose_topic:=/odom; an XTF carries its navigation)")
        for ping in survey:
            if ping.has_pose:
                return survey.crs
    raise MosaicError(f"{path}: no ping has a pose (pose topic {survey.pose_topic})")


@dataclass
class MosaicSummary:
    """What a mosaic run did (printed by the command)."""

    output: str = ""
    crs: str = ""
    inputs: list[tuple[str, StreamCounts]] = field(default_factory=list)
    resolution: float = 0.0
    width: int = 0
    height: int = 0
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    pixels_with_data: int = 0
    spooled_tiles: int = 0
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = [f"mosaic: {self.output}  {self.width} x {self.height} px at {self.resolution:g} m"
               f", CRS {self.crs or '(none)'}"]
        w, s, e, n = self.bounds
        out.append(f"  bounds: west {w:.2f}, south {s:.2f}, east {e:.2f}, north {n:.2f}")
        share = self.pixels_with_data / max(1, self.width * self.height)
        out.append(f"  pixels with data: {self.pixels_with_data} ({100 * share:.1f} %)")
        for name, c in self.inputs:
            skipped = ", ".join(f"{k} {v}" for k, v in sorted(c.skipped.items())) or "none"
            out.append(f"  {name}: {c.pings_read} pings read, {c.pings_transformed} placed "
                       f"({c.pings_with_pose} with a pose), skipped: {skipped}")
        out.append(f"  {self.seconds:.1f} s; tiles spooled to disk: {self.spooled_tiles}")
        out.extend(f"  note: {n}" for n in self.notes)
        return out


def make_mosaic(args: argparse.Namespace, bar_advance=None) -> MosaicSummary:
    """The whole command without its printing (arguments as ``add_arguments`` makes them)."""
    start = time.perf_counter()
    given = resolve_parameters(args.params, args.param)
    out = Path(args.output)
    check_output(out, args.overwrite)
    png = Path(args.png) if args.png else None
    if png is not None:
        check_output(png, args.overwrite, "--png")
    if not (math.isfinite(args.resolution) and args.resolution > 0):
        raise MosaicError(f"--resolution must be a positive number of metres, got "
                          f"{args.resolution}")
    crss = [(p, survey_crs(p, given, args)) for p in args.inputs]
    distinct = sorted({c for _, c in crss})
    if args.crs:
        target = args.crs
        if parse_crs(target) is None:
            raise MosaicError(f"--crs {target!r} is not a CRS pyproj knows")
    elif len(distinct) > 1:
        which = "; ".join(f"{p.name}: {c or '(none)'}" for p, c in crss)
        raise MosaicError(f"the inputs are in different CRSs ({which}); say which to mosaic "
                          f"in with --crs")
    else:
        target = distinct[0]
    summary = MosaicSummary(output=str(out), crs=target, resolution=args.resolution)
    if parse_crs(target) is None:
        summary.notes.append(f"{target!r} is a local frame, not a CRS: the GeoTIFF has none")
    acc: MosaicAccumulator | None = None
    fault = ""
    try:
        for path, crs in crss:
            project = Reprojection(crs, target)
            counts = StreamCounts()
            summary.inputs.append((path.name, counts))
            try:
                for chunk in canonical_chunks(path, given, ping_topic=args.ping_topic,
                                               altitude_topic=args.altitude_topic,
                                               xtf_pair=args.xtf_pair, counts=counts,
                                               progress=bar_advance):
                    offsets = chunk.grid.display_offsets
                    if acc is None:
                        acc = MosaicAccumulator(args.resolution, offsets,
                                                blend=Blend(args.blend),
                                                weight_scale=args.weight_scale,
                                                max_gap=args.max_gap,
                                                max_memory_mb=args.max_memory,
                                                spool_dir=out.resolve().parent)
                    x, y, h = project(*chunk.positions)
                    acc.add(chunk.canonical, x, y, h, offsets=offsets)
            except SssCanonicalError as e:  # a corrupt input: mosaic what was read, then say so
                fault = f"{path}: {e}"
            if acc is not None:
                acc.end_line()  # never join two inputs
            if fault:
                break
        if acc is None:
            raise MosaicError("no input gave a canonical ping: nothing to mosaic")
        grid, summary.pixels_with_data = write_accumulated(
            out, acc, target, overwrite=args.overwrite, tags={
                "SOFTWARE": "sss_canonical_ros mosaic",
                "BLEND": args.blend, "INPUTS": ", ".join(p.name for p in args.inputs)})
        summary.width, summary.height, summary.bounds = grid.width, grid.height, grid.bounds
        summary.spooled_tiles = acc.evictions
    finally:
        if acc is not None:
            acc.close()
    if fault:
        raise MosaicError(f"{fault} (the mosaic {out} holds what was read before it)")
    if png is not None:
        from sss_canonical_ros.mosaic.preview import write_preview

        write_preview(out, png, title=f"{out.name}: {args.resolution:g} m, {target or 'local'}")
    summary.seconds = time.perf_counter() - start
    return summary


def run(args: argparse.Namespace) -> int:
    """``sss-canonical mosaic``; returns the exit code (bad input raises SssCanonicalError)."""
    with progress_bar(args, "mosaic") as bar:
        summary = make_mosaic(args, bar.advance)
    if not args.quiet:
        print("\n".join(summary.lines()))
    return 0
