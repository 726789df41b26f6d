"""A mosaic of surveys: every input read with ``replay``'s parameters and through its pipeline
(``io.canonical``: the rows ``replay`` writes), each canonical row placed by its ping's pose
(docs/spec.md section 6.1) into one raster (``mosaic.accumulate``), written window by window as
a tiled, compressed GeoTIFF with overviews (``mosaic.writer``), and a preview PNG if asked.

**Bad input**, MosaicError with the reason: an input without a pose source or with no ping
having a pose, mixed CRSs (``mosaic.crs``), a CRS pyproj does not know, an output that exists
(without ``overwrite``, or one the package did not write) or whose folder does not exist or is
not writable. A corrupt or truncated input stops the reading there: the mosaic of everything
read before the fault is written (a valid GeoTIFF), then the fault is raised; later inputs are
not read.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.canonical import StreamCounts, canonical_chunks
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.mosaic.accumulate import MosaicAccumulator
from sss_canonical_ros.mosaic.crs import Reprojection, choose_crs, survey_crs
from sss_canonical_ros.mosaic.grid import MosaicError
from sss_canonical_ros.mosaic.options import MosaicOptions
from sss_canonical_ros.mosaic.preview import write_preview
from sss_canonical_ros.mosaic.writer import parse_crs, write_accumulated

__all__ = ["MosaicSummary", "make_mosaic"]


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


class _Placement:
    """The inputs' canonical rows placed into one accumulator, input after input."""

    def __init__(self, options: MosaicOptions, target: str,
                 progress: Callable[[int], None] | None) -> None:
        self.options, self.target, self.progress = options, target, progress
        self.acc: MosaicAccumulator | None = None
        self.fault = ""  # a corrupt input: what was read before it is still mosaicked

    def add_input(self, source: SurveySource, crs: str, counts: StreamCounts) -> None:
        project = Reprojection(crs, self.target)
        o = self.options
        try:
            for chunk in canonical_chunks(source, counts=counts, progress=self.progress):
                offsets = chunk.grid.display_offsets
                if self.acc is None:
                    self.acc = MosaicAccumulator(
                        o.resolution, offsets, blend=o.blend, weight_scale=o.weight_scale,
                        max_gap=o.max_gap, max_memory_mb=o.max_memory,
                        spool_dir=Path(o.output).resolve().parent)
                x, y, h = project(*chunk.positions)
                self.acc.add(chunk.canonical, x, y, h, offsets=offsets)
        except SssCanonicalError as e:
            self.fault = f"{source.path}: {e}"
        if self.acc is not None:
            self.acc.end_line()  # never join two inputs


def make_mosaic(source: SurveySource, options: MosaicOptions,
                progress: Callable[[int], None] | None = None) -> MosaicSummary:
    """The mosaic of every input of ``source`` (module docstring); ``progress(1)`` after each
    ping read. Bad input or options raise MosaicError (SssCanonicalError) with the reason."""
    start = time.perf_counter()
    options.check()
    inputs = source.each()
    crss = [(s, survey_crs(s)) for s in inputs]
    target = choose_crs([(s.path.name, crs) for s, crs in crss], options.crs)
    out = Path(options.output)
    summary = MosaicSummary(output=str(out), crs=target, resolution=options.resolution)
    if parse_crs(target) is None:
        summary.notes.append(f"{target!r} is a local frame, not a CRS: the GeoTIFF has none")
    placement = _Placement(options, target, progress)
    try:
        for s, crs in crss:
            counts = StreamCounts()
            summary.inputs.append((s.path.name, counts))
            placement.add_input(s, crs, counts)
            if placement.fault:
                break
        acc = placement.acc
        if acc is None:
            raise MosaicError("no input gave a canonical ping: nothing to mosaic")
        grid, summary.pixels_with_data = write_accumulated(
            out, acc, target, overwrite=options.overwrite, tags={
                "SOFTWARE": "sss_canonical_ros mosaic", "BLEND": options.blend.value,
                "INPUTS": ", ".join(s.path.name for s in inputs)})
        summary.width, summary.height, summary.bounds = grid.width, grid.height, grid.bounds
        summary.spooled_tiles = acc.evictions
    finally:
        if placement.acc is not None:
            placement.acc.close()
    if placement.fault:
        raise MosaicError(f"{placement.fault} (the mosaic {out} holds what was read before it)")
    if options.png is not None:
        write_preview(out, options.png, overwrite=options.overwrite,
                      title=f"{out.name}: {options.resolution:g} m, {target or 'local'}")
    summary.seconds = time.perf_counter() - start
    return summary
