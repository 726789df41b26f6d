"""``sss-canonical batch``: many surveys replayed on Dask (docs/batch.md).

The command line of :func:`sss_canonical_ros.batch.batch`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sss_canonical_ros.batch import BatchInterrupted, BatchSummary, batch
from sss_canonical_ros.commands.exits import EXIT_BAD_INPUT, EXIT_OK
from sss_canonical_ros.commands.options import (
    add_mosaic_options,
    add_survey_options,
    mosaic_options_from,
    survey_source_from,
)
from sss_canonical_ros.commands.progress import Bar, ProgressMode, progress_bar, progress_mode
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.mosaic.options import MosaicOptions

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical batch``."""
    parser.description = (
        "Replay many surveys on Dask: each INPUT (rosbag2 folder, .mcap or .xtf; a folder is "
        "searched for all three) becomes OUTDIR/<name>/ with the canonical bag (canonical/) and "
        "canonical.npz, as 'replay INPUT -o ... --npz' writes them. OUTDIR/manifest.json lists "
        "every input with its status; a rerun skips inputs already done with the same "
        "parameters. Exit 1 when any input failed."
    )
    parser.add_argument("inputs", metavar="INPUT", nargs="+", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file, or a folder holding them")
    parser.add_argument("-o", "--output", metavar="OUTDIR", type=Path, required=True,
                        help="folder of the outputs and manifest.json (created if needed)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the Dask cluster at ADDRESS (tcp://host:8786); default: "
                        "an embedded cluster on this machine")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the embedded cluster (default: one per core)")
    parser.add_argument("--dashboard", metavar="HOST:PORT", default="127.0.0.1:0",
                        help="dashboard address of the embedded cluster (default: a free port "
                        "on loopback)")
    add_survey_options(parser)
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a batch's earlier outputs made with other parameters "
                        "(and an existing --mosaic GeoTIFF this package wrote)")
    m = parser.add_argument_group("mosaic of the whole batch (as sss-canonical mosaic)")
    m.add_argument("--mosaic", metavar="MOSAIC.tif", type=Path,
                   help="also build the GeoTIFF mosaic of every input done, on the cluster")
    add_mosaic_options(m, resolution_required=False)


def _started(summary: BatchSummary) -> None:
    where = summary.dashboard or "none (install bokeh for the dashboard)"
    print(f"cluster   {summary.scheduler}, {summary.workers} workers; dashboard {where}",
          flush=True)


def _print(summary: BatchSummary, quiet: bool) -> None:
    """Each failed input's one line on stderr; the totals on stdout (unless quiet)."""
    for line in summary.lines():
        if line.startswith("failed"):
            print(f"sss-canonical batch: {line}", file=sys.stderr)
        elif not quiet:
            print(line)


class _Bars:
    """Two bars, files and pings, as the batch reports its progress (drawn from the first
    report on, so that they start below the cluster's line)."""

    def __init__(self, args: argparse.Namespace) -> None:
        self._args = args
        self._bars: tuple[Bar, Bar] | None = None

    def __call__(self, files_done: int, files: int, pings_read: int,
                 pings_total: int | None) -> None:
        if self._bars is None:
            self._bars = (progress_bar(self._args, "batch", unit="file"),
                          progress_bar(self._args, "pings"))
        self._bars[0].reach(files_done, files)
        self._bars[1].reach(pings_read, pings_total)

    def close(self) -> None:
        if self._bars is not None:
            for bar in reversed(self._bars):
                bar.close()
            self._bars = None


def _mosaic_options(args: argparse.Namespace) -> MosaicOptions | None:
    if args.mosaic is None:
        if args.resolution is not None or args.crs is not None:
            raise SssCanonicalError("--resolution and --crs are options of --mosaic")
        return None
    if args.resolution is None:
        raise SssCanonicalError("--mosaic needs --resolution M (the pixel size, m)")
    return mosaic_options_from(args, args.mosaic)


def run(args: argparse.Namespace) -> int:
    """``sss-canonical batch``; returns the exit code (a bad parameter raises)."""
    source = survey_source_from(args)
    mosaic = _mosaic_options(args)
    bars = _Bars(args)
    try:
        summary = batch(
            source, args.output, scheduler=args.scheduler, workers=args.workers,
            overwrite=args.overwrite,
            progress=None if progress_mode(args) is ProgressMode.NEVER else bars,
            dashboard=args.dashboard,
            on_start=None if args.quiet else _started, mosaic=mosaic,
        )
    except BatchInterrupted as e:
        bars.close()
        _print(e.summary, args.quiet)
        raise
    finally:
        bars.close()
    _print(summary, args.quiet)
    return EXIT_OK if summary.ok else EXIT_BAD_INPUT
